"""decide() and adapt() time of the OnlineDecoder with and without session adaptation, one
thread, one synthetic subject's 4-min stream at 15 Hz. The session decoder gets a yes / no
every 2 s (from the stream's own intent, for timing only: this measures cost, not accuracy)
so that its residual correction is fitted and active.

    nice -n 10 taskset -c 0 .venv/bin/python -m research.adaptation.latency
"""
import copy
import json
import time

import numpy as np


def main():
    import torch

    from brave_sim.decode.online import OnlineDecoder
    from brave_sim.eeg.filters import StreamingFilter
    from brave_sim.eeg.synthetic import EEGGenerator, make_cohort
    from brave_sim.interfaces import Chunk
    from research.adaptation.offline_session import intent_schedule

    torch.set_num_threads(1)
    base = OnlineDecoder.from_bundle("models/default", threshold=0.45, hysteresis=0.05)
    fs = base.sfreq
    intents = intent_schedule(4.0, 123, fs)
    raw = EEGGenerator(make_cohort(4, 7)[3], seed=123).generate(intents)
    filtered = StreamingFilter(fs, 16, band=(8.0, 30.0), order=4, notch=50.0).process(raw)
    out = {}
    for adaptation in (None, "session"):
        dec = copy.copy(base)
        dec.adaptation = adaptation
        dec.reset()
        decide, adapt, pos = [], [], 0
        for k in range(int(filtered.shape[1] / fs * 15)):
            t = k / 15
            upto = min(int(t * fs) + 1, filtered.shape[1])
            dec.push(Chunk(filtered[:, pos:upto].astype(np.float32), np.arange(pos, upto) / fs, {}))
            pos = upto
            t0 = time.perf_counter()
            d = dec.decide(t)
            decide.append(time.perf_counter() - t0)
            if adaptation and d is not None and d.label != "idle" and k % 30 == 0 and pos >= 150:
                window = (dec.ica_matrix @ filtered[:, pos - 150:pos]).astype(np.float32)
                t0 = time.perf_counter()
                dec.adapt(window, d.label, accepted=d.label == intents[pos - 1])
                adapt.append(time.perf_counter() - t0)
        row = {"decide_ms_p50": np.percentile(decide, 50) * 1e3, "decide_ms_p99": np.percentile(decide, 99) * 1e3,
               "decisions": len(decide)}
        if adapt:
            row.update(adapt_ms_p50=np.percentile(adapt, 50) * 1e3, adapt_ms_p99=np.percentile(adapt, 99) * 1e3,
                       adapt_calls=len(adapt), refitted=dec.session.W is not None)
        out[str(adaptation)] = {k: (round(float(v), 3) if isinstance(v, float) else v) for k, v in row.items()}
        print(adaptation, json.dumps(out[str(adaptation)]), flush=True)


if __name__ == "__main__":
    main()
