"""``pets-usd template``: write the default cat asset."""

from __future__ import annotations


def add_parser(sub, name, help_text):
    from pets_usd.cli.arguments import add_force, add_skinning
    from pets_usd.core.species.quad import BODY_LENGTH_RANGE, CAT_BODY_LENGTH

    p = sub.add_parser(name, help=help_text, description="Write the default cat asset: the quad skeleton (25 joints), "
                       "an SDF-built skinned mesh with Gaussian-bone weights, and a UsdPreviewSurface material.")
    p.add_argument("-o", "--output", required=True, help="output layer (.usda or .usdc)")
    add_skinning(p)
    lo, hi = BODY_LENGTH_RANGE
    p.add_argument("--body-length", type=float, default=CAT_BODY_LENGTH,
                   help=f"nose to tail base, metres, {lo:g} to {hi:g} (default {CAT_BODY_LENGTH:g})")
    add_force(p)
    return p


def run(args) -> int:
    from pets_usd.cli.arguments import flags_for
    from pets_usd.core.io import check_writable
    from pets_usd.core.species.template import default_cat
    from pets_usd.usd.asset import write_cat_asset

    check_writable(args.output, args.force)
    with flags_for():
        template = default_cat(args.body_length)
    path = write_cat_asset(template, args.output, skinning=args.skinning, force=args.force)
    print(f"wrote {path} ({template.num_vertices} vertices, {template.skeleton.num_joints} joints, {args.skinning})")
    return 0
