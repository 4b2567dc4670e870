#!/usr/bin/python3
"""Elastic constants of a body.h5's linearized bonds, read with h5py and summed with numpy (an
implementation independent of libcg): c_ijkl = 1/V sum_I sum_{k in I} 1/2 V_I V_J C_ik zeta_j
zeta_l, V the summed node volume; C11 = c_1111, C12 = c_1122, C44 = c_1212 (cubic, x y z axes).
Prints them for the full micromodulus tensor C (what cg-pd's linear_tensor simulates) and for
its central projection (e.C e) e e^T (what pmb_bond simulates).
Usage: body_elastic.py body.h5 [...]"""
import sys

import h5py
import numpy as np


def constants(C, z, w, V):
    c = np.einsum("k,kij,kl,km->iljm", w, C, z, z) / V  # c[i,l,j,m] = c_iljm (i, k of C; j, l of zeta)
    return c[0, 0, 0, 0], c[0, 0, 1, 1], c[0, 1, 0, 1]


for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        vol = f["nodes/volume"][...]
        off = f["bonds/offsets"][...]
        J = f["bonds/partners"][...]
        z = f["bonds/xi"][...]
        C = f["bonds/micromodulus_tensor"][...]
        kind = f.attrs["kind"]
        kind = kind.decode() if isinstance(kind, bytes) else kind
    I = np.repeat(np.arange(len(vol)), np.diff(off))
    w = 0.5 * vol[I] * vol[J]
    e = z / np.linalg.norm(z, axis=1)[:, None]
    cent = np.einsum("ki,kij,kj->k", e, C, e)[:, None, None] * np.einsum("ki,kj->kij", e, e)
    V = vol.sum()
    full = constants(C, z, w, V)
    proj = constants(cent, z, w, V)
    print(f"{kind:12s} full C: C11 {full[0]:.2f} C12 {full[1]:.2f} C44 {full[2]:.2f} | "
          f"central (pmb_bond): C11 {proj[0]:.2f} C12 {proj[1]:.2f} C44 {proj[2]:.2f}")
