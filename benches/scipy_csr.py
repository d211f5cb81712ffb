"""Peer measurement: one scipy.sparse CSR mat-vec (eq. 9 in pull form,
float32) on edge lists that wasn wrote. Not a test.

    pip install scipy numpy
    wasn bench activation --peer-scipy              # runs this script itself
    wasn bench activation --edge-lists /tmp/edges   # or: write the lists,
    python3 benches/scipy_csr.py /tmp/edges/*.bin   # then time them here

A `.bin` list is a little-endian u64 node count, then (from u32, to u32,
weight f32) per edge; any other file is the text form (the node count on the
first line, then `from to weight` per line). Two timings per list: the
public `m @ x`, which allocates its result, and scipy's own kernel into a
preallocated vector (`_sparsetools.csr_matvec`, when this scipy has it). The
faster is reported as `scipy_ms`: the strongest peer. With `--serve` it
answers timing requests on stdin (see the end of this file).
"""
import sys
import time

import numpy as np
import scipy.sparse as sp

try:
    from scipy.sparse._sparsetools import csr_matvec
except ImportError:  # older or newer layouts: the public API only
    csr_matvec = None


def read(path):
    if path.endswith(".bin"):
        with open(path, "rb") as f:
            n = int(np.frombuffer(f.read(8), dtype="<u8")[0])
            rec = np.fromfile(f, dtype=[("a", "<u4"), ("b", "<u4"), ("w", "<f4")])
        return n, rec["a"].astype(np.int64), rec["b"].astype(np.int64), rec["w"]
    with open(path) as f:
        n = int(f.readline())
        data = np.loadtxt(f, dtype=np.float64, ndmin=2)
    return n, data[:, 0].astype(np.int64), data[:, 1].astype(np.int64), data[:, 2].astype(np.float32)


def median_ms(f, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    times.sort()
    return times[len(times) // 2] * 1e3


def load(path):
    n, src, dst, w = read(path)
    # Pull form: row = target, column = source.
    m = sp.csr_matrix((w.astype(np.float32), (dst, src)), shape=(n, n))
    x = (np.arange(n) % 7 / 7.0).astype(np.float32)
    return n, m, x


def timings(n, m, x, runs):
    public = median_ms(lambda: m @ x, runs)
    kernel = float("inf")
    if csr_matvec is not None:
        y = np.zeros(n, dtype=np.float32)

        # The kernel adds into y; left unzeroed between runs, as the values
        # do not change the time, so that a memset is not charged to scipy.
        def into():
            csr_matvec(n, n, m.indptr, m.indices, m.data, x, y)

        kernel = median_ms(into, runs)
    return public, kernel


runs = 9
serve = False
paths = []
for arg in sys.argv[1:]:
    if arg.startswith("--runs="):
        runs = max(1, int(arg.split("=", 1)[1]))
    elif arg == "--serve":
        serve = True
    else:
        paths.append(arg)

if serve:
    # wasn's interleaved rounds: load every list, say "ready", then answer
    # each line "K" with the time of list K, so that wasn's passes and
    # scipy's take turns under the same machine load.
    mats = [load(p) for p in paths]
    print("ready", flush=True)
    for line in sys.stdin:
        public, kernel = timings(*mats[int(line)], runs)
        print(f"public_ms={public:.4f}\tkernel_ms={kernel:.4f}\tscipy_ms={min(public, kernel):.4f}",
              flush=True)
else:
    for path in paths:
        n, m, x = load(path)
        public, kernel = timings(n, m, x, runs)
        print(f"{path}\tedges={m.nnz}\tpublic_ms={public:.3f}\tkernel_ms={kernel:.3f}"
              f"\tscipy_ms={min(public, kernel):.3f}")
