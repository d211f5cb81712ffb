"""Peer measurement: scipy.sparse CSR mat-vec on the edge lists that
`wasn bench activation --edge-lists DIR` writes. Not a test.

    pip install scipy numpy
    wasn bench activation --edge-lists /tmp/edges
    python3 benches/scipy_csr.py /tmp/edges/*.txt
"""
import sys
import time

import numpy as np
import scipy.sparse as sp

for path in sys.argv[1:]:
    with open(path) as f:
        n = int(f.readline())
        data = np.loadtxt(f, dtype=np.float64, ndmin=2)
    rows = data[:, 1].astype(np.int64)  # pull form: row = target
    cols = data[:, 0].astype(np.int64)
    m = sp.csr_matrix((data[:, 2].astype(np.float32), (rows, cols)), shape=(n, n))
    x = (np.arange(n) % 7 / 7.0).astype(np.float32)
    times = []
    for _ in range(9):
        t = time.perf_counter()
        m @ x
        times.append(time.perf_counter() - t)
    times.sort()
    print(f"{path}\tedges={m.nnz}\tscipy_ms={times[4] * 1e3:.2f}")
