"""One way to open the voice path's ONNX models: CPU only, a fixed number of threads (the
listener shares a small board with the decoder, and one thread keeps latencies predictable)."""
from __future__ import annotations

import os


def cpu_session(path: str | os.PathLike, threads: int = 1):
    """An onnxruntime session on the CPU with `threads` intra-op threads and one inter-op thread."""
    import onnxruntime  # imported on use: choosing a back-end that does not need it stays cheap

    opts = onnxruntime.SessionOptions()
    opts.intra_op_num_threads = int(threads)
    opts.inter_op_num_threads = 1
    return onnxruntime.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])
