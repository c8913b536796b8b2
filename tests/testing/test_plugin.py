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
    written = pytester.runpytest("-k", "golden", "--pets-usd-update-golden")
    written.assert_outcomes(passed=1)
    again = pytester.runpytest("-k", "golden")
    again.assert_outcomes(passed=1)


LAZY_FILE = '''
import sys

def test_loading_the_plugin_imported_no_usd():
    assert "pxr" not in sys.modules and "pets_usd.testing.compare" not in sys.modules and "torch" not in sys.modules

def test_a_fixture_imports_what_it_needs(usd_assert_equal):
    assert "pxr" in sys.modules
'''


def test_plugin_is_lazy_and_its_options_are_namespaced(pytester):
    """A fresh pytest process loads the entry-point plugin without importing pxr; --help lists --pets-usd-* only."""
    pytester.makepyfile(test_lazy=LAZY_FILE)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider")  # the pytest11 entry point loads the plugin
    result.assert_outcomes(passed=2)
    helptext = pytester.runpytest_subprocess("--help").stdout.str()
    assert "--pets-usd-update-golden" in helptext
    assert "--update-golden" not in helptext.replace("--pets-usd-update-golden", "")


VALID_FILE = '''
from pxr import Usd, UsdGeom

def test_valid(usd_assert_valid):
    s = Usd.Stage.CreateInMemory()
    s.SetDefaultPrim(UsdGeom.Xform.Define(s, "/World").GetPrim())
    UsdGeom.SetStageMetersPerUnit(s, 1.0)
    UsdGeom.SetStageUpAxis(s, "Y")
    usd_assert_valid(s)

def test_invalid(usd_assert_valid):
    s = Usd.Stage.CreateInMemory()
    UsdGeom.Xform.Define(s, "/World")
    usd_assert_valid(s)
'''


def test_usd_assert_valid_passes_a_clean_stage_and_lists_the_errors_of_another(pytester):
    pytester.makepyfile(test_valid=VALID_FILE)
    result = pytester.runpytest("-p", "no:cacheprovider")
    result.assert_outcomes(passed=1, failed=1)
    result.stdout.fnmatch_lines(["*UsdValidation error*", "*defaultPrim*"])
