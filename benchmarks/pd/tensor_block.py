#!/usr/bin/python3
"""Writes a body.h5 of an n^3 simple-cubic block (spacing 1, lj units) whose bonds are PMB's at
horizon 3 (every pair within 3.0001, c = 1, LAMMPS partial volumes folded into each bond's c):
cg-pd's pmb on the lattice block and linear_tensor / pmb_bond on this body then evaluate the same
bonds, so their bond-loop rates compare per bond.
Usage: tensor_block.py N OUT.h5"""
import sys

import h5py
import numpy as np

n = int(sys.argv[1])
out = sys.argv[2]
delta, lc = 3.0001, 1.0
g = np.arange(n, dtype=float) + 0.5
X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
x = np.stack([X.ravel(order="F"), Y.ravel(order="F"), Z.ravel(order="F")], axis=1)  # node i + n (j + n k)
N = x.shape[0]
r = np.arange(-3, 4)
off = np.array([(a, b, c) for c in r for b in r for a in r if 0 < a * a + b * b + c * c <= delta * delta])
L = np.linalg.norm(off, axis=1)
beta = np.where(np.abs(L - delta) <= 0.5 * lc, (-1.0 / lc) * L + (1.0 + (delta - 0.5 * lc) / lc), 1.0)
idx = np.arange(N)
i3 = np.stack([idx % n, (idx // n) % n, idx // (n * n)], axis=1)
rows, cols, vecs, cs = [], [], [], []
for m, l, b in zip(off, L, beta):
    j3 = i3 + m
    ok = np.all((j3 >= 0) & (j3 < n), axis=1)
    rows.append(idx[ok])
    cols.append(j3[ok, 0] + n * (j3[ok, 1] + n * j3[ok, 2]))
    vecs.append(np.repeat(m[None, :].astype(float), ok.sum(), axis=0))
    cs.append(np.full(ok.sum(), b))
rows, cols = np.concatenate(rows), np.concatenate(cols)
vecs, cs = np.concatenate(vecs), np.concatenate(cs)
order = np.lexsort((cols, rows))
rows, cols, vecs, cs = rows[order], cols[order], vecs[order], cs[order]
offsets = np.zeros(N + 1, dtype=np.int64)
np.add.at(offsets, rows + 1, 1)
offsets = np.cumsum(offsets)
with h5py.File(out, "w") as f:
    f.attrs["format"] = "cg-body"
    f.attrs["schema_version"] = np.int64(1)
    f.attrs["units"] = "lj"
    nd = f.create_group("nodes")
    nd["x"] = x
    nd["volume"] = np.ones(N)
    nd["mass"] = np.ones(N)
    nd.attrs["lattice_spacing"] = lc
    bo = f.create_group("bonds")
    bo["offsets"] = offsets
    bo["partners"] = cols.astype(np.int32)
    bo["xi"] = vecs
    bo["micromodulus"] = cs
print(f"{N} nodes, {len(cols)} directed bonds -> {out}")
