"""The cue page in a real browser (headless Chromium) while a short wall-clock session runs:
every cue shown, in order, with its arrow, its tone, and on time by the page's own clock."""
import os
import shutil
import signal
import subprocess
import threading
import time

import pytest

from brave_sim.session.calibration import record_calibration
from brave_sim.session.cue_display import WebCueDisplay

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARROWS = {"left": "\u2190", "right": "\u2192"}

# On time: the page shows each cue within 100 ms of its scheduled time. What matters is the
# decoder's window (1.2 s, cut at the recording's cue time): 100 ms moves < 10 % of it, and a
# person's reaction to a visual cue (about 250 ms, spread of some 50 ms) blurs onsets by as much
# anyway. The page measures on its own clock (offset to the server's learnt from the fastest
# round trip), and shows cues from the schedule sent ahead, so a late message is not a late cue.
ON_TIME_S = 0.100


class Schedule:
    """The session as record_calibration announces it."""

    def on_start(self, *, trials, t_start, **_):
        self.trials, self.t_start = list(trials), t_start


def _browser(url, tmp_path):
    """Headless Chromium on `url`, in its own process group (its helpers are stopped with it)."""
    return subprocess.Popen(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--autoplay-policy=no-user-gesture-required", f"--user-data-dir={tmp_path / 'profile'}",
         url],
        stdout=subprocess.DEVNULL, stderr=open(tmp_path / "chromium.log", "wb"),
        start_new_session=True)


def _stop(browser, display):
    """After the page acknowledged the end (or 10 s): the browser, then the server."""
    deadline = time.monotonic() + 10
    while not any(a["kind"] == "end" for a in display.acks) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(browser.pid, signal.SIGTERM)
    browser.wait(timeout=20)
    display.close()


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (the Makefile installs it)")
def test_the_page_shows_every_cue_in_order_and_on_time(tmp_path):
    display = WebCueDisplay()
    browser = _browser(display.url, tmp_path)
    try:
        assert display.wait_for_page(90), "chromium never opened the cue page: " + \
            (tmp_path / "chromium.log").read_text(errors="replace")[-2000:]
        schedule = Schedule()
        raw = record_calibration("synthetic", 2, seed=3, trial_s=0.6, rest_s=0.4,
                                 classes=("left", "right"), observers=[display, schedule],
                                 wall_clock=True)
    finally:
        _stop(browser, display)

    cues = display.cue_acks()
    assert [(a["index"], a["label"]) for a in cues] == \
        [(i, label) for i, (_, label) in enumerate(schedule.trials)]
    assert [a["text"] for a in cues] == [ARROWS[label] for _, label in schedule.trials]
    assert all(a["tone"] for a in cues), "the page played no tone at a cue onset"
    for a, (onset, _) in zip(cues, schedule.trials):
        assert a["scheduled_s"] == pytest.approx(schedule.t_start + onset, abs=1e-6)
        # the page's clock is off the server's by at most half its round trip: the true latency
        # is within that of the measured one, and the ack cannot reach the server before the
        # cue was shown
        uncertain = a["sync_rtt_s"] / 2
        assert abs(a["latency_s"]) + uncertain <= ON_TIME_S, display.acks
        assert a["ack_delay_s"] >= -uncertain - 0.001, display.acks
        assert not a["due_on_arrival"], display.acks
    # the 2 s before the first cue count down 2, 1 (the short rests leave no room for one)
    assert [(a["index"], a["digit"], a["text"]) for a in display.acks if a["kind"] == "countdown"] \
        == [(0, 2, "+"), (0, 1, "+")]    # the 2 is due at the start itself: due_on_arrival
    rests = [a["index"] for a in display.acks if a["kind"] == "rest"]
    assert rests == list(range(len(schedule.trials)))
    assert [a["text"] for a in display.acks if a["kind"] == "end"] == ["done"]
    assert list(raw.annotations.description) == [label for _, label in schedule.trials]


class FirstCue(Schedule):
    """Also signals when the first cue has been given."""

    def __init__(self):
        self.given = threading.Event()

    def on_cue(self, t, label, duration_s):
        self.given.set()


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (the Makefile installs it)")
def test_a_page_opened_mid_session_shows_the_cues_still_to_come_on_time(tmp_path):
    display, schedule = WebCueDisplay(), FirstCue()
    session = threading.Thread(target=record_calibration, args=("synthetic", 2), kwargs=dict(
        seed=5, trial_s=0.8, rest_s=0.6, classes=("left", "right"),
        observers=[display, schedule], wall_clock=True))
    session.start()
    assert schedule.given.wait(30)
    browser = _browser(display.url, tmp_path)
    try:
        assert display.wait_for_page(90), "chromium never opened the cue page"
        session.join(60)
    finally:
        _stop(browser, display)
    assert not session.is_alive()
    cues = display.cue_acks()
    # what the page acknowledges is what was still to come when it joined: a tail of the
    # schedule, in order (the first cue had already been given), each on time
    n = len(schedule.trials)
    assert [a["index"] for a in cues] == list(range(n - len(cues), n)) and len(cues) < n, \
        display.acks
    # one due just as the page joined is shown at once and says so: late by the joining
    for a in cues[1:] if cues and cues[0]["due_on_arrival"] else cues:
        assert not a["due_on_arrival"], display.acks
        assert abs(a["latency_s"]) + a["sync_rtt_s"] / 2 <= ON_TIME_S, display.acks
    assert [a["text"] for a in display.acks if a["kind"] == "end"] == ["done"]


def test_a_busy_port_is_one_sentence(tmp_path):
    from brave_sim.errors import BraveError

    first = WebCueDisplay()
    try:
        with pytest.raises(BraveError, match="cannot listen"):
            WebCueDisplay(port=int(first.url.rsplit(":", 1)[1].strip("/")))
    finally:
        first.close()
