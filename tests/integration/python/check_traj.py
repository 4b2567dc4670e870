"""Opens a cg-md trajectory with h5py and MDAnalysis' H5MD reader and prints what each sees
as JSON, so the C++ test can compare both with its own reader."""
import json
import sys
import warnings

warnings.simplefilter("ignore")
import h5py  # noqa: E402
from MDAnalysis.coordinates.H5MD import H5MDReader  # noqa: E402

path = sys.argv[1]
out = {}
with h5py.File(path, "r") as f:
    pos = f["particles/all/position/value"]
    out["h5py_shape"] = list(pos.shape)
    out["h5py_last_x0"] = [float(v) for v in pos[-1, 0, :]]
    out["h5py_edges0"] = [float(v) for v in f["particles/all/box/edges/value"][0].ravel()]
r = H5MDReader(path, convert_units=False)
out["mda_n_atoms"] = int(r.n_atoms)
out["mda_n_frames"] = int(r.n_frames)
ts = r[len(r) - 1]
out["mda_last_x0"] = [float(v) for v in ts.positions[0]]
out["mda_dimensions"] = [float(v) for v in ts.dimensions]
out["mda_temperature"] = float(ts.data["temperature"])
print(json.dumps(out))
