"""The EEG source spec string is parsed in one place, into its named parts."""
import pytest

from brave_sim.eeg.spec import SourceSpec
from brave_sim.errors import BraveError


@pytest.mark.parametrize("text, parts", [
    ("none", {"kind": "none"}),
    ("Synthetic", {"kind": "synthetic"}),
    ("replay:rec.fif", {"kind": "replay", "files": ("rec.fif",)}),
    ("intent-replay:a.edf, b.edf,", {"kind": "intent-replay", "files": ("a.edf", "b.edf")}),
    ("lsl:", {"kind": "lsl", "stream": None}),
    ("lsl:OpenBCI", {"kind": "lsl", "stream": "OpenBCI"}),
    ("brainflow:", {"kind": "brainflow", "board": "cyton_daisy", "board_options": {}}),
    ("brainflow:playback,file=rec.csv,gain=24", {"kind": "brainflow", "board": "playback",
                                                 "board_options": {"file": "rec.csv", "gain": "24"}}),
])
def test_each_kind_is_parsed_into_its_parts(text, parts):
    spec = SourceSpec.parse(text)
    assert {k: getattr(spec, k) for k in parts} == parts
    assert SourceSpec.parse(str(spec)) == spec
    assert spec.live == (spec.kind in ("lsl", "brainflow"))


@pytest.mark.parametrize("text, says", [
    ("telepathy", "unknown EEG source"),
    ("replay", "needs an argument"),
    ("replay:", "replay needs a file"),
    ("replay:a.fif,b.fif", "replay plays one file"),
    ("synthetic:7", "takes no argument"),
    ("brainflow:cyton,port=/dev/x", "is not KEY=VALUE"),
])
def test_a_malformed_spec_is_one_sentence(text, says):
    with pytest.raises(BraveError, match=says):
        SourceSpec.parse(text)


def test_files_resolve_without_touching_the_rest():
    spec = SourceSpec.parse("intent-replay:a.edf,b.edf").with_files(lambda f: f"/data/{f}")
    assert str(spec) == "intent-replay:/data/a.edf,/data/b.edf"


def test_the_scenario_parses_its_source_once(tmp_path):
    from brave_sim.scenario import scenario_from_dict

    sc = scenario_from_dict({"eeg": {"source": "intent-replay:x.edf,y.edf"}}, "test")
    assert sc.eeg.source == "intent-replay:x.edf,y.edf" and sc.eeg.spec.files == ("x.edf", "y.edf")
    with pytest.raises(BraveError, match="'eeg' is invalid: replay plays one file"):
        scenario_from_dict({"eeg": {"source": "replay:a,b"}}, "test")
