"""``pets-usd validate``: every pxr.UsdValidation validator, errors with their prim paths."""

from __future__ import annotations

import sys


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Run every pxr.UsdValidation validator on each file and print "
                       "each error with its prim path. Exit 1 on any validation error, 3 on an unreadable file, 0 when clean.")
    p.add_argument("files", nargs="+", metavar="FILE", help="USD files (.usda, .usdc, .usdz)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only errors")
    return p


def run(args) -> int:
    import time

    from pets_usd.cli.main import EXIT_INPUT, EXIT_OK, EXIT_VALIDATION, emit_json
    from pets_usd.core.errors import PetsError
    from pets_usd.usd.validate import validate_layer

    as_json = getattr(args, "json", False)
    failed = unreadable = False
    files = []
    t_all = time.perf_counter()
    for path in args.files:
        t0 = time.perf_counter()
        try:
            issues = validate_layer(path)
        except PetsError as exc:
            print(f"pets-usd validate: error: {exc}", file=sys.stderr)
            unreadable = True
            files.append({"path": path, "readable": False, "ok": False, "error": str(exc), "errors": [],
                          "seconds": time.perf_counter() - t0})
            continue
        files.append({"path": path, "readable": True, "ok": not issues, "seconds": time.perf_counter() - t0,
                      "errors": [{"identifier": i.identifier, "message": i.message, "sites": list(i.sites)} for i in issues]})
        if not as_json:
            for issue in issues:
                print(f"{path}: {issue}")
        if issues:
            failed = True
        elif not args.quiet and not as_json:
            print(f"{path}: ok")
    code = EXIT_INPUT if unreadable else (EXIT_VALIDATION if failed else EXIT_OK)
    if as_json:
        emit_json({"command": "validate", "ok": code == EXIT_OK, "exit_code": code, "files": files,
                   "errors": sum(len(f["errors"]) for f in files), "timings": {"total": time.perf_counter() - t_all}})
    return code
