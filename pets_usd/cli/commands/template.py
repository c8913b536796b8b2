"""``pets-usd template``: write the default cat asset."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    p = sub.add_parser(name, help=help_text, description="Write the default cat asset: the quad skeleton (25 joints), "
                       "an SDF-built skinned mesh with Gaussian-bone weights, and a UsdPreviewSurface material.")
    p.add_argument("-o", "--output", required=True, help="output layer (.usda or .usdc)")
    p.add_argument("--skinning", choices=["dqs", "lbs"], default="dqs",
                   help="skel:skinningMethod: dqs = dualQuaternion (default), lbs = classicLinear")
    p.add_argument("--body-length", type=float, default=0.45, help="nose to tail base, metres (default 0.45)")
    p.add_argument("--force", action="store_true", help="overwrite the output if it exists")
    return p


def run(args) -> int:
    from pets_usd.core.io import check_writable
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.asset import write_cat_asset

    check_writable(args.output, args.force)
    if not 0.05 <= args.body_length <= 5:
        from pets_usd.cli.main import CLIError

        raise CLIError(f"--body-length {args.body_length}: expected 0.05 to 5 metres")
    template = default_cat(args.body_length)
    path = write_cat_asset(template, args.output, skinning=args.skinning, force=args.force)
    print(f"wrote {path} ({template.num_vertices} vertices, {template.skeleton.num_joints} joints, {args.skinning})")
    return 0
