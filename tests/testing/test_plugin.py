pytest_plugins = ["pytester"]

TEST_FILE = '''
from pxr import Usd, UsdGeom

def make(path, radius):
    s = Usd.Stage.CreateNew(str(path))
    sphere = UsdGeom.Sphere.Define(s, "/World/Ball")
    sphere.CreateRadiusAttr(1.0)
    sphere.GetRadiusAttr().Set(radius, 3)
    s.SetDefaultPrim(s.GetPrimAtPath("/World"))
    s.Save()
    return path

def test_equal(tmp_path, usd_assert_equal):
    usd_assert_equal(make(tmp_path / "a.usda", 2.0), make(tmp_path / "b.usda", 2.0 + 1e-9))

def test_differs(tmp_path, usd_assert_equal):
    usd_assert_equal(make(tmp_path / "a.usda", 2.0), make(tmp_path / "b.usda", 2.5))

def test_golden(tmp_path, usd_golden):
    usd_golden(make(tmp_path / "a.usda", 2.0), "ball")
'''


def test_plugin_passes_equal_and_names_the_difference(pytester):
    pytester.makepyfile(test_stages=TEST_FILE)
    result = pytester.runpytest("-k", "equal or differs")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*/World/Ball.radius at time 3: value differs: expected 2.0, got 2.5*"])
    result.stdout.fnmatch_lines(["*flattened layer diff*"])


def test_golden_fixture_writes_then_compares(pytester):
    pytester.makepyfile(test_stages=TEST_FILE)
    missing = pytester.runpytest("-k", "golden")
    missing.assert_outcomes(failed=1)
    written = pytester.runpytest("-k", "golden", "--update-golden")
    written.assert_outcomes(passed=1)
    again = pytester.runpytest("-k", "golden")
    again.assert_outcomes(passed=1)
