"""``python -m pets_usd.cli``: the same as the ``pets-usd`` console script."""

from pets_usd.cli.main import run

run()
