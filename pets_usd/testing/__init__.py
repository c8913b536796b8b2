"""Testing helpers for people who test authored USD stages (also a pytest plugin)."""

from pets_usd.testing.compare import StageDifference, assert_stages_equal, diff_stages

__all__ = ["StageDifference", "assert_stages_equal", "diff_stages"]
