"""Checks of pucker's exports with the real readers (ASE, VTK) against the HDF5 files read
with h5py; one check per call: python3 tests/export_readers.py CHECK ARGS... (tests/test_export.sh).
Exits 0 when the check holds, else prints why and exits 1."""
import csv
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np


def fail(msg):
    print(msg)
    sys.exit(1)


def close(got, want, rtol, atol, what):
    got, want = np.asarray(got, float), np.asarray(want, float)
    if got.shape != want.shape:
        fail(f"{what}: shape {got.shape}, want {want.shape}")
    bad = ~(np.abs(got - want) <= atol + rtol * np.abs(want))
    if bad.any():
        i = np.argmax(bad)
        fail(f"{what}: {got.flat[i]!r} vs {want.flat[i]!r} (rtol {rtol}, atol {atol})")


def state(path):
    with h5py.File(path, "r") as f:
        return {"r": f["/state/positions"][...], "energy": float(f["/state"].attrs["energy"]),
                "e_bend": float(f["/state"].attrs["e_bend"]),
                "imp": f["/model/impurity_nodes"][...]}


def catalog_minima(path):
    """energy of the first record of each minimum, in minimum order"""
    with h5py.File(path, "r") as f:
        n_rec, n_min = f["/committed"][...]
        recs = f["/records"][:n_rec]
        return [float(recs[m["record"]]["energy"]) for m in f["/minima"][:n_min]]


# The exported energy is evaluated again on the stored state, the stored one came from the
# relaxer's last evaluation of the same coordinates: equal up to summation order (1e-12).
RTOL_E = 1e-12


def xyz_state(h5, xyz):
    import ase.io
    a = ase.io.read(xyz)
    s = state(h5)
    if len(a) != len(s["r"]):
        fail(f"{len(a)} atoms, want {len(s['r'])} nodes")
    # positions: both pk_model_node_cartesian of the same doubles, printed with 17 digits
    close(a.positions, s["r"], 0.0, 0.0, "positions")
    if list(a.pbc) != [True, True, False]:
        fail(f"pbc {a.pbc}")
    close(a.get_potential_energy(), s["energy"], RTOL_E, 0.0, "energy")
    close(a.arrays["height"], s["r"][:, 2] - s["r"][:, 2].mean(), 1e-12, 1e-15, "height")
    imp = a.arrays["impurity"]
    if sorted(np.nonzero(imp >= 0)[0]) != sorted(s["imp"]):
        fail("impurity column marks other nodes than /model/impurity_nodes")
    if set(a.get_chemical_symbols()) - {"C", "N"}:
        fail("unexpected species")
    # a buckled single impurity (gamma 30 > gamma_c) is up or down, never flat
    if not all(abs(a.arrays["spin"][i]) == 1 for i in s["imp"]):
        fail(f"impurity spins {a.arrays['spin'][s['imp']]}")


def xyz_catalog(h5, xyz):
    import ase.io
    frames = ase.io.read(xyz, index=":")
    want = catalog_minima(h5)
    if len(frames) != len(want):
        fail(f"{len(frames)} frames, want {len(want)} minima")
    close([fr.get_potential_energy() for fr in frames], want, RTOL_E, 0.0, "frame energies")
    if [fr.info["frame"] for fr in frames] != list(range(len(want))):
        fail("frame numbers")


def vtp_read(path):
    import vtk
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK reader error {r.GetErrorCode()}")
    return r.GetOutput()


def vtp_state(h5, vtp):
    from vtk.util.numpy_support import vtk_to_numpy
    pd = vtp_read(vtp)
    s = state(h5)
    n = len(s["r"])
    pts = vtk_to_numpy(pd.GetPoints().GetData())
    node = vtk_to_numpy(pd.GetPointData().GetArray("node"))
    if pd.GetNumberOfPoints() < n or pd.GetNumberOfPolys() != 2 * n:
        fail(f"{pd.GetNumberOfPoints()} points, {pd.GetNumberOfPolys()} triangles for {n} nodes")
    close(pts[:n], s["r"], 0.0, 0.0, "the first N points are the nodes")
    close(pts[n:, 2], s["r"][node[n:], 2], 0.0, 0.0, "copied corners keep their node's z")
    fb = vtk_to_numpy(pd.GetCellData().GetArray("bending_energy"))
    close(fb.sum(), s["e_bend"], 1e-10, 0.0, "faces' bending energy vs /state e_bend")
    h = vtk_to_numpy(pd.GetPointData().GetArray("height"))
    close(h[:n], s["r"][:, 2] - s["r"][:, 2].mean(), 1e-12, 1e-15, "height")


def pvd_catalog(h5, pvd):
    from vtk.util.numpy_support import vtk_to_numpy
    want = catalog_minima(h5)
    sets = ET.parse(pvd).getroot().findall("./Collection/DataSet")
    if len(sets) != len(want):
        fail(f"{len(sets)} data sets, want {len(want)} minima")
    for j, ds in enumerate(sets):
        if float(ds.get("timestep")) != j:
            fail(f"timestep {ds.get('timestep')} for minimum {j}")
        pd = vtp_read(os.path.join(os.path.dirname(pvd), ds.get("file")))
        e = vtk_to_numpy(pd.GetFieldData().GetArray("energy"))[0]
        close(e, want[j], RTOL_E, 0.0, f"minimum {j} energy")


def csv_state(h5, path):
    s = state(h5)
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if len(rows) != len(s["r"]):
        fail(f"{len(rows)} rows, want {len(s['r'])}")
    xyz = np.array([[float(r["x"]), float(r["y"]), float(r["z"])] for r in rows])
    close(xyz, s["r"], 0.0, 0.0, "positions")
    e = sum(float(r["e_stretch"]) + float(r["e_bend"]) for r in rows)
    close(e, s["energy"], 1e-10, 0.0, "node energies sum to /state energy")


def png(path):
    import matplotlib.image
    img = matplotlib.image.imread(path)
    if img.ndim != 3 or img.shape[0] < 100 or img.shape[1] < 100:
        fail(f"image shape {img.shape}")


if __name__ == "__main__":
    globals()[sys.argv[1]](*sys.argv[2:])
