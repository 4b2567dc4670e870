#pragma once
// The figure of cg-dispersion: a Python (matplotlib, h5py) script run on the HDF5 table,
//   python3 - dispersion.h5 figure.png   (script on stdin; `cg-dispersion --plot-script` prints it)
// Sources on dense paths are drawn as lines branch by branch, trajectory sources (a few
// commensurate points) as markers with error bars; high-symmetry points label the k axis.
namespace cg_dispersion_tool {

inline const char* plot_script() {
  return R"PY(
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import h5py
import numpy as np

h5, png = sys.argv[1], sys.argv[2]
LEN = {"metal": "Å", "real": "Å", "si": "m", "lj": "σ"}
TIME = {"metal": "ps", "real": "fs", "si": "s", "lj": "τ"}
with h5py.File(h5, "r") as f:
    units = f.attrs["units"]
    units = units.decode() if isinstance(units, bytes) else str(units)
    thz = units in ("metal", "real", "si")
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    markers = "osD^v<>"
    nsparse = 0
    ndense = 0
    styles = ["-", "--", ":", "-."]
    for i, name in enumerate(f["sources"]):
        g = f["sources"][name]
        kind = g.attrs["kind"]
        kind = kind.decode() if isinstance(kind, bytes) else str(kind)
        k = g["k"][()]
        w = g["frequency_THz"][()] if thz else g["omega"][()]
        col = colours[i % len(colours)]
        method = g.attrs["method"]
        method = method.decode() if isinstance(method, bytes) else str(method)
        label = "%s (%s, %s)" % (name, kind.replace("_", " "), method.replace("_", " "))
        if kind in ("fluctuation", "sed"):
            err = g["omega_error"][()] if "omega_error" in g else None
            if err is not None and thz:
                err = err * {"metal": 1.0, "real": 1e3, "si": 1e-12}[units] / (2 * np.pi)
            for b in range(w.shape[1]):
                ax.errorbar(k, w[:, b], yerr=None if err is None else err[:, b], fmt=markers[nsparse % len(markers)],
                            ms=4, color=col, mfc="none", capsize=2, lw=0.8, label=label if b == 0 else None)
            nsparse += 1
        else:
            seg = g["segment"][()]
            # break the lines where the path jumps (same k, different segment start)
            breaks = [j for j in range(1, len(k)) if seg[j] != seg[j - 1] and k[j] == k[j - 1]]
            for b in range(w.shape[1]):
                start = 0
                for j in breaks + [len(k)]:
                    ax.plot(k[start:j], w[start:j, b], styles[ndense % len(styles)], color=col, lw=1.2,
                            label=label if (b == 0 and start == 0) else None)
                    start = j
            ndense += 1
    tk = f["path"]["tick_k"][()]
    tl = [t.decode() if isinstance(t, bytes) else str(t) for t in f["path"]["tick_label"][()]]
    tl = [t.replace("G", r"$\Gamma$") for t in tl]
    for x in tk:
        ax.axvline(x, color="0.7", lw=0.6, zorder=0)
    ax.set_xticks(tk)
    ax.set_xticklabels(tl)
    ax.set_xlim(tk[0], tk[-1])
    ax.axhline(0, color="0.5", lw=0.5)
    ax.set_xlabel("wave vector along the path, k (1/%s)" % LEN.get(units, "L"))
    if thz:
        ax.set_ylabel("frequency ν = ω/2π (THz)")
    else:
        ax.set_ylabel("angular frequency ω (1/%s, %s units)" % (TIME.get(units, "T"), units))
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.legend(loc="best", fontsize=8, frameon=False)
    ax.set_title("dispersion along %s" % (f["path"].attrs["path"].decode() if isinstance(f["path"].attrs["path"], bytes)
                                         else str(f["path"].attrs["path"])), fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=150, format="png")
)PY";
}

}  // namespace cg_dispersion_tool
