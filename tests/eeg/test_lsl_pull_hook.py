"""LSLSource.on_pull, the latency benchmark's hook: one call per pull that returned samples,
with the time it returned and how many; the data read is the same with it on or off."""
import time
import uuid

import numpy as np
import pylsl

from brave_sim.clock import WallClock
from brave_sim.eeg.lsl import LSLSource
from brave_sim.interfaces import CYTON_DAISY_CHANNELS


def test_pull_hook_times_each_pull_and_changes_nothing():
    assert LSLSource.on_pull is None  # off unless a measurement sets it
    name = f"brave-test-hook-{uuid.uuid4().hex[:8]}"
    si = pylsl.StreamInfo(name, "EEG", 16, 125.0, pylsl.cf_float32, name)
    chans = si.desc().append_child("channels")
    for label in CYTON_DAISY_CHANNELS:
        ch = chans.append_child("channel")
        ch.append_child_value("label", label)
        ch.append_child_value("unit", "microvolts")
    outlet = pylsl.StreamOutlet(si)
    clock = WallClock()
    plain, hooked = LSLSource(name, clock, timeout=30), LSLSource(name, clock, timeout=30)
    calls = []
    hooked.on_pull = lambda t, n: calls.append((t, n))
    # both inlets connected: wait until each has seen a first sample
    deadline = time.monotonic() + 30
    seen = {"plain": 0, "hooked": 0}
    while time.monotonic() < deadline and not all(seen.values()):
        outlet.push_sample([0.0] * 16)
        time.sleep(0.02)
        seen["plain"] += plain.read().n_samples
        seen["hooked"] += hooked.read().n_samples
    assert all(seen.values())
    calls.clear()
    assert hooked.read().n_samples == 0 and not calls  # an empty pull is not timed

    block = np.arange(16 * 10, dtype=np.float32).reshape(10, 16)
    outlet.push_chunk(block.tolist())
    got = {"plain": [], "hooked": [], "spans": []}
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and sum(c.n_samples for c in got["hooked"]) < 10:
        time.sleep(0.02)
        got["plain"].append(plain.read())
        before = time.monotonic()
        got["hooked"].append(hooked.read())
        got["spans"].append((before, time.monotonic(), got["hooked"][-1].n_samples))
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and sum(c.n_samples for c in got["plain"]) < 10:
        time.sleep(0.02)
        got["plain"].append(plain.read())
    a = np.concatenate([c.data for c in got["plain"] if c.n_samples], 1)
    b = np.concatenate([c.data for c in got["hooked"] if c.n_samples], 1)
    assert np.array_equal(a, block.T) and np.array_equal(b, block.T)
    pulls = [(lo, hi, n) for lo, hi, n in got["spans"] if n]
    assert [n for _, n in calls] == [n for _, _, n in pulls]
    assert all(lo <= t <= hi for (t, _), (lo, hi, _) in zip(calls, pulls))
    plain.close()
    hooked.close()
    del outlet
