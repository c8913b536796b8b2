"""``pets-usd validate``: every pxr.UsdValidation validator, errors with their prim paths."""

from __future__ import annotations

import sys


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Run every pxr.UsdValidation validator on each file and print "
                       "each error with its prim path. Exit 1 on any validation error, 2 on an unreadable file, 0 when clean.")
    p.add_argument("files", nargs="+", metavar="FILE", help="USD files (.usda, .usdc, .usdz)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    return p


def run(args) -> int:
    from pets_usd.core.errors import PetsError
    from pets_usd.usd.validate import validate_layer

    failed = unreadable = False
    for path in args.files:
        try:
            issues = validate_layer(path)
        except PetsError as exc:
            print(f"pets-usd validate: error: {exc}", file=sys.stderr)
            unreadable = True
            continue
        for issue in issues:
            print(f"{path}: {issue}")
        if issues:
            failed = True
        elif not args.quiet:
            print(f"{path}: ok")
    return 2 if unreadable else (1 if failed else 0)
