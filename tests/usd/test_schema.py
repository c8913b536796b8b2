import subprocess
import sys


def test_schema_apply_api_in_fresh_process():
    code = (
        "import pets_usd\n"
        "from pxr import Usd\n"
        "s = Usd.Stage.CreateInMemory()\n"
        "p = s.DefinePrim('/A', 'Xform')\n"
        "assert p.ApplyAPI('PetsProvenanceAPI') and p.ApplyAPI('PetsBehaviorAPI')\n"
        "assert p.GetAttribute('pets:provenance:seed').Get() == 0\n"
        "assert p.GetAttribute('pets:behavior').Get() == 'idle'\n"
        "k = s.DefinePrim('/K', 'Skeleton')\n"
        "assert k.ApplyAPI('PetsLimbAPI') and k.GetAttribute('pets:limb:joints').Get() is not None\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
    assert "Warning" not in out.stderr, out.stderr
