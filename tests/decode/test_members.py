"""The member registry is what the ensemble, bundles and `brave train --members` go by."""
import pytest

from brave_sim.decode import BraveEnsemble
from brave_sim.decode.bundle import BUNDLED_MEMBERS as BUNDLE_HOLDS
from brave_sim.decode.models.members import BUNDLED_MEMBERS, GRAPH_MEMBERS, KNOWN_MEMBERS, MEMBER_NAMES, MEMBERS


def test_every_registered_member_can_be_made_and_no_other():
    ens = BraveEnsemble()
    for name in KNOWN_MEMBERS:
        assert hasattr(ens.make_member(name), "fit")
    with pytest.raises(ValueError, match="unknown ensemble member"):
        ens.make_member("svm")
    assert ens.members == MEMBER_NAMES == ("lstm", "cnn", "rf")


def test_bundles_hold_the_registered_members():
    assert BUNDLE_HOLDS is BUNDLED_MEMBERS and set(MEMBER_NAMES) <= set(GRAPH_MEMBERS)
    assert "csp" in MEMBERS and "csp" in GRAPH_MEMBERS and "ts" in BUNDLED_MEMBERS and "ts" not in GRAPH_MEMBERS
