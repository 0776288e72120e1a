"""The session report: built from a real small session, rendered by headless Chromium; missing
and damaged parts are sentences, never a crash."""
import base64
import json
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from brave_sim.cli import main
from brave_sim.session.calibration import record_calibration
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, CYTON_DAISY_SFREQ
from brave_sim.session.folder import SessionFolder
from brave_sim.session.report import SECTIONS, build_report, chance_bound, travel_shares

REPO = Path(__file__).resolve().parents[2]
FAST = ["--epochs", "1", "--members", "rf,cnn", "--no-ica", "--step", "50", "--quiet"]
#: the synthetic wearer (cohort 7, subject 3, as tests/decode/test_operating_point.py uses)
WEARER = ["--source", "synthetic", "--cohort-seed", "7", "--subject", "3", "--seed", "1003"]
FIGURES = ("Power spectra", "ERD/ERS maps (C3, C4)", "CSP patterns (left vs right)",
           "Calibration accuracy (cross-validated)", "Operating point", "Bit budget (goal selection)",
           "Who moved the arm")


def check_fixture(bad="O2"):
    """A check.json shaped as the signal-check contract shapes it (hand-written: a fixture)."""
    return {"go": False, "reason": f"{bad} is flat",
            "channels": [{"name": c, "verdict": "bad" if c == bad else "ok",
                          "reason": "flat (0.0 uV rms)" if c == bad else "",
                          "impedance_kohm": None if c == bad else 8.0 + i}
                         for i, c in enumerate(CYTON_DAISY_CHANNELS)]}


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    """A small real session: a signal-check file, a synthetic calibration saved as FIF, the
    decoder `brave calibrate` trains on that same recording with its operating point, one run."""
    root = tmp_path_factory.mktemp("sessions")
    s = SessionFolder.create("w1", source="synthetic", ch_names=CYTON_DAISY_CHANNELS,
                             sfreq=CYTON_DAISY_SFREQ, root=root)
    check = s.step_dir("check") / "check.json"
    check.write_text(json.dumps(check_fixture()))
    s.record_step("check", outputs={"check": check}, summary={"go": False})
    raw = record_calibration("synthetic", 4, seed=1003, subject=3, cohort_seed=7, log=lambda *a: None)
    fif = s.step_dir("calibrate") / "raw.fif"
    raw.save(fif, verbose="error")
    s.record_step("calibrate", outputs={"raw": fif})
    assert main(["calibrate", *WEARER, "--trials", "4", "--out", str(s.step_dir("train")),
                 "--rest-false", "0.1", "--operating-trials", "2", *FAST]) == 0
    s.record_step("train", outputs={"bundle": s.step_dir("train")})
    run = s.step_dir("run") / "1"
    assert main(["run", str(REPO / "scenarios" / "ci_smoke.toml"), "--out", str(run), "--quiet"]) == 0
    s.record_step("run", outputs={"run": run})
    return s


class _Page(HTMLParser):
    """The text and the images of a rendered page."""

    def __init__(self, dom: str):
        super().__init__()
        self.text, self.images, self._in_code = [], [], 0
        self.feed(dom)

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            self.images.append(dict(attrs))
        self._in_code += tag in ("script", "style")

    def handle_endtag(self, tag):
        self._in_code -= tag in ("script", "style")

    def handle_data(self, data):
        if not self._in_code:
            self.text.append(data)

    @property
    def body(self) -> str:
        return " ".join(" ".join(self.text).split())

    def figures(self) -> dict:
        """alt (the section title) -> decoded PNG bytes of every embedded figure (not the logo)."""
        prefix = "data:image/png;base64,"
        return {img.get("alt"): base64.b64decode(img["src"][len(prefix):]) for img in self.images
                if "figure-img" in img.get("class", "") and img.get("src", "").startswith(prefix)}


def render(html_file: Path, tmp_path: Path) -> _Page:
    """The DOM Debian's Chromium builds from the page (headless, scripts run)."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("chromium is not installed (the Makefile's set-up installs it)")
    profile = tmp_path / "chromium-profile"
    out = subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                          f"--user-data-dir={profile}", "--virtual-time-budget=3000",
                          "--dump-dom", html_file.resolve().as_uri()],
                         capture_output=True, text=True, timeout=120, check=True)
    return _Page(out.stdout)


def test_the_report_of_a_whole_session_renders_every_section_with_its_figures(session, tmp_path):
    assert main(["session-report", str(session.path)]) == 0
    page = render(session.path / "report.html", tmp_path)
    text = page.body
    for title in SECTIONS + ("Who moved the arm",):
        assert title in text
    figures = page.figures()
    for title in FIGURES:
        assert figures[title][:8] == b"\x89PNG\r\n\x1a\n" and len(figures[title]) > 5000, title
    assert "could not be read" not in text and "yet (" not in text
    # the signal check: the verdict, the bad channel's reason, the impedance column
    assert "NO-GO : O2 is flat" in text and "flat (0.0 uV rms)" in text and "impedance kohm" in text
    # the accuracy caption names its method and the chance bound for this many trials
    n_trials = 3 * 4
    assert "Stratified 4-fold cross-validation" in text and "Combrisson & Jerbi 2015" in text
    assert f"exceeds {chance_bound(n_trials, 3):.1%}" in text
    # the confound audit of the same calibration, with its verdict
    assert ("No sign of the eyes" in text or "READS THE EYES" in text) and "0.5-4 Hz alone" in text
    # the run: who moved the arm, as the run's own summary says
    summary = json.loads((session.path / "runs" / "1" / "summary.json").read_text())
    assert f"{summary['decoder_travel_share']:.4g}" in text


def test_a_folder_with_only_its_session_file_says_what_is_missing(tmp_path):
    s = SessionFolder.create("new", source="synthetic", ch_names=CYTON_DAISY_CHANNELS,
                             sfreq=CYTON_DAISY_SFREQ, root=tmp_path)
    page = render(build_report(s), tmp_path)
    text = page.body
    for sentence in ("No signal check yet", "No calibration recording yet", "No decoder yet",
                     "No run yet", "No step done yet", "Next step: check"):
        assert sentence in text
    for title in SECTIONS:
        assert title in text
    assert page.figures() == {}


def test_damaged_parts_are_sentences_and_the_rest_is_still_built(session, tmp_path):
    copy = tmp_path / "w1"
    shutil.copytree(session.path, copy)
    (copy / "signal_check" / "check.json").write_text("{not json")
    weights = copy / "decoder" / "weights.safetensors"
    weights.write_bytes(weights.read_bytes()[:-8])
    (copy / "runs" / "2").mkdir()
    (copy / "runs" / "2" / "summary.json").write_text("[1, 2")
    shutil.rmtree(copy / "calibration")
    page = render(build_report(SessionFolder.open(copy)), tmp_path)
    text = page.body
    assert "signal_check/check.json is damaged" in text
    assert "was altered" in text  # the bundle's sha256 check, as a sentence
    assert "No decoder bundle, so no operating point" in text
    assert "Run 2: summary.json is damaged" in text
    assert "No calibration recording yet" in text
    assert set(page.figures()) == {"Who moved the arm"}


def test_the_chance_bound_is_the_binomial_one():
    # Combrisson & Jerbi 2015, table 1 (p < 0.05): 2 classes, 40 trials -> 62.5 %
    assert chance_bound(40, 2) == pytest.approx(0.625)
    assert chance_bound(100_000, 2) == pytest.approx(0.5, abs=0.005)
    assert chance_bound(12, 3) > 1 / 3


def test_travel_shares_are_the_ledgers_and_add_up():
    summary = {"travel_rad": {"decoder_rad": 1.0, "voice_rad": 0.5, "pose_rad": 2.5,
                              "decoder_cancelled_rad": 0.3}}
    shares = travel_shares(summary)
    assert shares == pytest.approx({"decoder": 0.25, "voice": 0.125, "pose": 0.625})
    assert travel_shares({"travel_rad": {}}) == {"decoder": None, "voice": None, "pose": None}


def test_a_folder_that_is_no_session_or_a_report_that_cannot_be_written_is_one_sentence(tmp_path, capsys):
    assert main(["session-report", str(tmp_path / "nowhere")]) == 2
    assert "no session" in capsys.readouterr().err
    s = SessionFolder.create("ro", source="synthetic", ch_names=CYTON_DAISY_CHANNELS,
                             sfreq=CYTON_DAISY_SFREQ, root=tmp_path)
    (s.path / "report.html").mkdir()  # a folder where the page should go
    assert main(["session-report", str(s.path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("brave: could not write the report") and "Traceback" not in err
