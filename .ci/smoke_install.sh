#!/usr/bin/env bash
# CI: the installed package, not the checkout. Builds the wheel and the sdist, installs each into a
# fresh virtual environment, and from a folder outside the repository runs --help, template,
# validate, a 1 s generate, a 1-frame render, package, info, and a pytest file that uses the plugin.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY=${PYTHON:-python3}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/pets-usd-smoke.XXXXXX")
trap 'rm -rf "$WORK"' EXIT
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} PIP_DISABLE_PIP_VERSION_CHECK=1
start=$(date +%s)

$PY -m pip install -q build "setuptools>=68"
$PY -m build --no-isolation --outdir "$WORK/dist" . >"$WORK/build.log" 2>&1 || { tail -30 "$WORK/build.log"; exit 1; }
ls -l "$WORK/dist"

cat >"$WORK/test_installed.py" <<'PYTEST'
"""Runs against the installed pets-usd, from outside the checkout, with its pytest plugin."""
import sys

import pets_usd


def test_the_package_is_the_installed_one():
    assert "site-packages" in pets_usd.__file__, pets_usd.__file__
    assert (pets_usd.PLUGIN_DIR / "plugInfo.json").is_file()


def test_cli_outputs_validate(usd_assert_valid):
    for layer in ("cat.usda", "shot.usda", "anim_shot_sample_0.usda", "shot.usdz"):
        usd_assert_valid(layer)


def test_schemas_registered_and_api(usd_assert_equal):
    from pxr import Usd

    stage = Usd.Stage.Open("shot.usda")
    anim = stage.GetPrimAtPath("/Shot/Cat/Motion")
    assert "PetsProvenanceAPI" in anim.GetAppliedSchemas()
    assert pets_usd.read_animation(stage).num_frames == 31
    usd_assert_equal("shot.usda", "shot.usda")


def test_golden(usd_golden):
    usd_golden("cat.usda", "cat")
PYTEST

smoke() {  # $1: wheel | sdist
  local kind=$1 venv="$WORK/venv-$1" run="$WORK/run-$1" artefact t0
  t0=$(date +%s)
  artefact=$(ls "$WORK"/dist/*."$([ "$kind" = wheel ] && echo whl || echo tar.gz)")
  $PY -m venv "$venv"
  "$venv/bin/python" -m pip install -q torch==2.13.0  # the CPU build first (as the Makefile does)
  "$venv/bin/python" -m pip install -q "$artefact" pytest
  mkdir -p "$run" && cp "$ROOT/samples/room.usda" "$run/" && cp "$WORK/test_installed.py" "$run/"
  (
    cd "$run"
    export PATH="$venv/bin:$PATH"
    set -x
    pets-usd --help >/dev/null
    pets-usd info
    pets-usd template -o cat.usda
    pets-usd validate cat.usda room.usda
    pets-usd generate --scene room.usda --pet cat.usda --auto-start --samples 1 --seconds 1 -o shot.usda --json
    grep -q 'modelId = "sha256:[0-9a-f]*+rests:sha256:' anim_shot_sample_0.usda  # the rest expert shipped and loaded
    pets-usd render shot.usda -o frames --frames 0:0 --res 64x48 --spp 4 --format png --json
    pets-usd package shot.usda -o shot.usdz
    python -m pytest -q -p no:cacheprovider test_installed.py --pets-usd-update-golden
    python -m pytest -q -p no:cacheprovider test_installed.py
  )
  echo "smoke ($kind): ok in $(( $(date +%s) - t0 )) s"
}

smoke wheel
smoke sdist
echo "smoke_install: wheel and sdist ok in $(( $(date +%s) - start )) s"
