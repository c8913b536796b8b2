"""A tiny procedural corpus for the dataset tests (3 rooms x 2 clips)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def corpus(tmp_path_factory):
    from pets_usd.synth.corpus import CorpusConfig, build_corpus

    out = tmp_path_factory.mktemp("data_corpus") / "corpus"
    build_corpus(out, CorpusConfig(scenes=3, clips_per_scene=2, seed=21), workers=1)
    return out
