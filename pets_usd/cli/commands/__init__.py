"""One module per ``pets-usd`` command; each defines ``add_parser(sub, name, help_text)`` and ``run(args)``."""

__all__ = ["corpus_report", "demo", "eval", "fit", "generate", "import_", "render", "rig", "synth", "template", "train",
           "validate"]
