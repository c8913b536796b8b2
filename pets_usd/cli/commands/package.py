"""``pets-usd package``: bundle a shot and its dependencies into one .usdz (UsdUtils)."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description=(
        "Bundle a shot layer with every layer and texture it references (all motion variants included) into one "
        ".usdz with UsdUtils.CreateNewUsdzPackage, then check the package with every UsdValidation validator "
        "(the usdUtils package validators included). Exit 3 on a bad shot or a package that fails validation; "
        "nothing is left behind then."))
    p.add_argument("shot", metavar="SHOT", help="shot layer (.usda/.usdc), e.g. from pets-usd generate")
    p.add_argument("-o", "--output", required=True, metavar="USDZ", help="package to write (.usdz)")
    p.add_argument("--arkit", action="store_true", help="UsdUtils.CreateNewARKitUsdzPackage: flatten into one layer for ARKit")
    p.add_argument("--force", action="store_true", help="overwrite the package if it exists")
    p.add_argument("--json", action="store_true", help="print one JSON object (the package, its files, timings)")
    return p


def run(args) -> int:
    import time
    import zipfile

    from pets_usd.usd.shot import package_shot

    t0 = time.perf_counter()
    out = package_shot(args.shot, args.output, force=args.force, arkit=args.arkit)
    with zipfile.ZipFile(out) as z:
        names = z.namelist()
    if args.json:
        from pets_usd.cli.main import emit_json

        emit_json({"command": "package", "ok": True, "exit_code": 0, "package": str(out), "contents": names,
                   "bytes": out.stat().st_size, "timings": {"total": time.perf_counter() - t0}})
        return 0
    print(f"wrote {out} ({len(names)} files, {out.stat().st_size / 1e6:.1f} MB): {', '.join(names)}")
    return 0
