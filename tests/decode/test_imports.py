"""The decode runtime imports light, and decode never imports the session that records for it."""
import subprocess
import sys

import pytest


def _loaded_after(module: str) -> set[str]:
    code = (f"import sys, {module}\n"
            "print(' '.join(m for m in sys.modules if m.startswith(('torch', 'brave_sim.session'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(out.stdout.split())


@pytest.mark.parametrize("module", ["brave_sim.decode", "brave_sim.decode.online",
                                    "brave_sim.decode.operating_point",
                                    "brave_sim.decode.train_settings",
                                    "brave_sim.decode.models", "brave_sim.decode.evaluation",
                                    "brave_sim.metrics"])
def test_importing_the_runtime_does_not_import_torch(module):
    assert "torch" not in _loaded_after(module)


def test_decode_does_not_import_session():
    loaded = _loaded_after("brave_sim.decode.cli, brave_sim.decode.train, brave_sim.decode.online")
    assert not {m for m in loaded if m.startswith("brave_sim.session")}
    assert "torch" in loaded       # the check would see torch where it is imported


def test_lazy_names_resolve_to_their_modules():
    import brave_sim.decode as decode
    from brave_sim.decode.models.ensemble import BraveEnsemble
    from brave_sim.decode.online import OnlineDecoder

    assert decode.BraveEnsemble is BraveEnsemble and decode.OnlineDecoder is OnlineDecoder
    with pytest.raises(AttributeError):
        decode.NoSuchThing  # noqa: B018
