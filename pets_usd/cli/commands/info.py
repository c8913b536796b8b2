"""``pets-usd info``: the version, the USD plug-in path and which optional parts are available."""

from __future__ import annotations

# (import name, distribution, what it adds); found with importlib, nothing heavy is imported.
OPTIONAL = [
    ("embreex", "embreex", "fast scene ray queries (the 'fast' extra)"),
    ("pyoidn", "pyoidn", "OIDN denoising of renders"),
    ("bpy", "bpy", "Blender Cycles comparison in benchmarks/bench_render.py (the 'blender' extra)"),
    ("yaml", "PyYAML", "YAML direction files for generate --direction"),
    ("hypothesis", "hypothesis", "the property tests (the 'dev' extra)"),
]
REQUIRED = [("pxr", "usd-core"), ("torch", "torch"), ("mitsuba", "mitsuba"), ("OpenImageIO", "OpenImageIO"),
            ("colour", "colour-science"), ("imageio_ffmpeg", "imageio-ffmpeg")]


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description=(
        "Print the pets-usd version, the USD plug-in folder holding the project's schemas (set "
        "PXR_PLUGINPATH_NAME to it to load them in usdview, Houdini, Maya or Omniverse without importing "
        "pets_usd), the Mitsuba variants that can render, and which optional parts are installed."))
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--plugin-path", action="store_true", help="print only the plug-in folder (for PXR_PLUGINPATH_NAME)")
    return p


def _version(dist: str) -> str | None:
    from importlib import metadata

    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _found(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


def gather() -> dict:
    """Everything ``info`` reports, as a JSON-ready dict."""
    import pets_usd
    from pxr import Plug, Usd

    from pets_usd.render.variant import find_libllvm19

    plugin = Plug.Registry().GetPluginWithName("petsUsd")
    llvm = find_libllvm19()
    variants = {"scalar_rgb": _found("mitsuba"), "llvm_ad_rgb": _found("mitsuba") and llvm is not None}
    return {
        "version": pets_usd.__version__,
        "plugin_path": str(pets_usd.PLUGIN_DIR),
        "plugin_registered": plugin is not None,
        "schemas": sorted(v.get("alias", {}).get("UsdSchemaBase", k) for k, v in
                          (plugin.metadata.get("Types", {}) if plugin else {}).items()),
        "usd_version": ".".join(str(v) for v in Usd.GetVersion()),
        "render_variants": variants,
        "default_variant": "llvm_ad_rgb" if variants["llvm_ad_rgb"] else "scalar_rgb",
        "libllvm19": llvm,
        "required": {dist: _version(dist) for _, dist in REQUIRED},
        "optional": {dist: {"installed": _found(mod), "version": _version(dist), "adds": adds} for mod, dist, adds in OPTIONAL},
    }


def run(args) -> int:
    info = gather()
    if args.plugin_path:
        print(info["plugin_path"])
        return 0
    if args.json:
        from pets_usd.cli.main import emit_json

        emit_json({"command": "info", "ok": True, "exit_code": 0, **info})
        return 0
    print(f"pets-usd {info['version']} (USD {info['usd_version']})")
    print(f"USD plug-in: {info['plugin_path']}")
    print(f"  load the schemas without pets_usd: export PXR_PLUGINPATH_NAME={info['plugin_path']}")
    print(f"  schemas: {', '.join(info['schemas']) or '(none registered)'}")
    v = info["render_variants"]
    print(f"render variants: scalar_rgb {'yes' if v['scalar_rgb'] else 'no'}, llvm_ad_rgb "
          f"{'yes (' + info['libllvm19'] + ')' if v['llvm_ad_rgb'] else 'no (apt-get install libllvm19)'}; "
          f"auto renders with {info['default_variant']}")
    print("required: " + ", ".join(f"{d} {ver or 'MISSING'}" for d, ver in info["required"].items()))
    print("optional:")
    for dist, o in info["optional"].items():
        print(f"  {dist}: {o['version'] or 'installed' if o['installed'] else 'not installed'} - {o['adds']}")
    return 0
