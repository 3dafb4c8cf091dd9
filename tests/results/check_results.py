#!/usr/bin/python3
"""Checks what a results file says it is, and its XDMF views, with Debian's python3-h5py.

usage: check_results.py run BOXDEM     runs a `tiny` box test of one cycle in a scratch folder and
                                       checks its file and sidecar (the file is written under a
                                       sub-folder, so a reference with a directory would show)
       check_results.py xdmf XDMF H5   checks an XDMF document against the HDF5 file it must
                                       name, H5 (a base name), lying beside it
Both open the XDMF with ParaView's XDMF Reader too where /usr/bin/pvpython is installed.
       check_results.py selftest       checks the H5MD checker on files it builds

The results file makes no H5MD claim (docs/results.md says why): no `h5md` group anywhere, since
H5MD 1.1 lets an H5MD root be any group and names it by that group. Its marker is the root's
`format` = "boxdem-results" and integer `format_version`. The H5MD rules below are written from
the H5MD 1.1.0 specification (releases/h5md-1.1.0 of the H5MD project): they check the checker
itself, and list what the file would break if it claimed H5MD. Exits 1 on the first failure."""
import json
import os
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

import h5py
import numpy as np

FORMAT = "boxdem-results"
FORMAT_VERSION = 2  # solver/scenario/box_results.hpp kResultsFormatVersion


def fail(message):
    print("check_results: FAIL: " + message)
    sys.exit(1)


# ---- H5MD 1.1 rules -------------------------------------------------------------------------


def _is_fixed_string_scalar(obj, name):
    """H5MD: `name`, `version`, `email` are "of fixed-length string datatype and of scalar
    dataspace"."""
    if name not in obj.attrs:
        return False
    aid = obj.attrs.get_id(name)
    t = aid.get_type()
    return (isinstance(t, h5py.h5t.TypeStringID) and not t.is_variable_str()
            and aid.shape == ())


def _is_integer_pair(obj, name):
    """H5MD: `version` is "of Integer datatype and of simple dataspace of rank 1 and size 2"."""
    if name not in obj.attrs:
        return False
    aid = obj.attrs.get_id(name)
    return isinstance(aid.get_type(), h5py.h5t.TypeIntegerID) and aid.shape == (2,)


def _element_rows(group, name, where, out):
    """An H5MD element: a dataset (time-independent), or a group with `step`, optional `time`
    and `value`, whose first dimension matches explicit `step`/`time`. Returns the sample
    count (None for a time-independent dataset)."""
    item = group[name]
    if isinstance(item, h5py.Dataset):
        return None
    if "value" not in item or not isinstance(item["value"], h5py.Dataset):
        out.append(f"{where}: a time-dependent element needs a `value` dataset")
        return None
    if "step" not in item or not isinstance(item["step"], h5py.Dataset):
        out.append(f"{where}: a time-dependent element needs `step`")
        return None
    step = item["step"]
    if step.dtype.kind not in "iu":
        out.append(f"{where}/step: must be Integer")
    value = item["value"]
    rows = value.shape[0] if value.shape else 0
    if step.shape != ():  # explicit storage: [variable], matching value's first dimension
        if len(step.shape) != 1 or step.shape[0] != rows:
            out.append(f"{where}/step: dimension {step.shape} does not match value's {rows}")
        if "time" in item and item["time"].shape != step.shape:
            out.append(f"{where}/time: dimension does not match step's")
    return rows


def h5md_violations(root):
    """The H5MD 1.1 rules `root` (an H5MD root group) breaks, as sentences."""
    out = []
    h5md = root.get("h5md")
    if not isinstance(h5md, h5py.Group):
        out.append("no `h5md` group: the only mandatory group at the H5MD root")
        h5md = {}  # the other groups' rules still apply
    elif not _is_integer_pair(h5md, "version"):
        out.append("h5md: `version` must be an Integer attribute of shape [2]")
    for grp, attrs in (("author", ("name",)), ("creator", ("name", "version"))):
        if not isinstance(h5md, h5py.Group):
            break
        if grp not in h5md or not isinstance(h5md[grp], h5py.Group):
            out.append(f"h5md: `{grp}` must be a group")
            continue
        for a in attrs:
            if not _is_fixed_string_scalar(h5md[grp], a):
                out.append(f"h5md/{grp}: `{a}` must be a fixed-length scalar string attribute")
    if "author" in h5md and "email" in h5md["author"].attrs:
        if not _is_fixed_string_scalar(h5md["author"], "email"):
            out.append("h5md/author: `email` must be a fixed-length scalar string attribute")
    if "modules" in h5md:
        for m, mod in h5md["modules"].items():
            if not _is_integer_pair(mod, "version"):
                out.append(f"h5md/modules/{m}: `version` must be an Integer attribute of shape [2]")

    standard = ("position", "image", "velocity", "force", "mass", "species", "id", "charge")
    for gname, g in (root["particles"].items() if "particles" in root else []):
        where = f"particles/{gname}"
        if not isinstance(g, h5py.Group):
            out.append(f"{where}: a particles subgroup must be a group")
            continue
        box = g.get("box")
        if not isinstance(box, h5py.Group):
            out.append(f"{where}: every particles subgroup must contain a `box` group")
        else:
            dim = box.attrs.get("dimension")
            if dim is None or np.ndim(dim) != 0 or np.asarray(dim).dtype.kind not in "iu":
                out.append(f"{where}/box: `dimension` must be a scalar Integer attribute")
                dim = None
            bnd = box.attrs.get("boundary")
            if bnd is None or dim is None or np.shape(bnd) != (int(dim),):
                out.append(f"{where}/box: `boundary` must be a string attribute of shape [D]")
            else:
                values = [b.decode() if isinstance(b, bytes) else str(b) for b in bnd]
                if any(v not in ("periodic", "none") for v in values):
                    out.append(f"{where}/box: `boundary` values are `periodic` or `none`")
                if any(v == "periodic" for v in values) and "edges" not in box:
                    out.append(f"{where}/box: `edges` is required unless every boundary is none")
        # "For each dataset, the particle index is accommodated by the second (first, in the
        # case of time-independence) array dimension": one particle count per subgroup.
        counts = {}
        for name in g:
            if name == "box":
                continue
            item = g[name]
            if isinstance(item, h5py.Group):
                _element_rows(g, name, f"{where}/{name}", out)
                value = item.get("value")
                if isinstance(value, h5py.Dataset) and len(value.shape) >= 2:
                    counts[name] = value.shape[1]
            elif item.shape:
                counts[name] = item.shape[0]
            elif name in standard:
                out.append(f"{where}/{name}: a particle element needs a particle dimension")
        if len(set(counts.values())) > 1:
            out.append(f"{where}: its datasets disagree on the particle count: {counts}")

    def observables(group, where):
        for name, item in group.items():
            if isinstance(item, h5py.Group) and "value" not in item and "step" not in item:
                observables(item, f"{where}/{name}")  # a subgroup of observables
            else:
                _element_rows(group, name, f"{where}/{name}", out)

    if "observables" in root:
        observables(root["observables"], "observables")

    for name, item in (root["connectivity"].items() if "connectivity" in root else []):
        where = f"connectivity/{name}"
        data = item if isinstance(item, h5py.Dataset) else item.get("value")
        if not isinstance(data, h5py.Dataset):
            out.append(f"{where}: a connectivity element is an Integer[N,T] dataset or a "
                       "time-dependent element of one")
            continue
        if data.dtype.kind not in "iu":
            out.append(f"{where}: tuples must be Integer")
        ref = item.attrs.get("particles_group")
        if not isinstance(ref, h5py.Reference) or not ref:
            out.append(f"{where}: needs a `particles_group` object reference attribute")
        elif not root[ref].name.startswith(root["particles"].name + "/"):
            out.append(f"{where}: `particles_group` must refer to a group in /particles")
    return out


def fixed(text):
    return np.bytes_(text.encode())  # fixed-length, as H5MD's string attributes are


def selftest(folder):
    path = os.path.join(folder, "h5md_conformant.h5")
    with h5py.File(path, "w") as f:
        h = f.create_group("h5md")
        h.attrs["version"] = np.array([1, 1], dtype=np.int32)
        h.create_group("author").attrs["name"] = fixed("A. Author")
        c = h.create_group("creator")
        c.attrs["name"] = fixed("selftest")
        c.attrs["version"] = fixed("1")
        g = f.create_group("particles/all")
        box = g.create_group("box")
        box.attrs["dimension"] = np.int32(3)
        box.attrs["boundary"] = np.array([b"none"] * 3, dtype="S4")
        g["position"] = np.zeros((4, 3))
        g["species"] = np.ones(4, dtype=np.int32)
        e = f.create_group("observables/energy")
        e["step"] = np.arange(5, dtype=np.int64)
        e["time"] = np.linspace(0.0, 1.0, 5)
        e["value"] = np.zeros(5)
        f["observables/volume"] = 1.0
        bonds = f.create_dataset("connectivity/bonds", data=np.array([[0, 1], [1, 2]]))
        bonds.attrs["particles_group"] = g.ref
    with h5py.File(path, "r") as f:
        got = h5md_violations(f)
        if got:
            fail(f"selftest: a conformant file is refused: {got}")

    # The marker results files carried in format version 1.
    with h5py.File(path, "a") as f:
        del f["h5md"]
        h = f.create_group("h5md")
        h.attrs["version"] = np.array([1.1])
        h.attrs["creator"] = "boxdem"
        g = f.create_group("particles/snapshot")
        g["position"] = np.zeros((4, 3))
        g["pebble_position"] = np.zeros((9, 3))
        f["observables/broken"] = np.zeros(5)
        e = f.create_group("observables/no_step")
        e["value"] = np.zeros(5)
        f.create_group("connectivity/network")["body_a"] = np.zeros(3, dtype=np.int64)
    with h5py.File(path, "r") as f:
        got = h5md_violations(f)
    expected = [
        "h5md: `version` must be an Integer attribute of shape [2]",
        "h5md: `author` must be a group",
        "h5md: `creator` must be a group",
        "particles/snapshot: every particles subgroup must contain a `box` group",
        "particles/snapshot: its datasets disagree on the particle count: "
        "{'pebble_position': 9, 'position': 4}",
        "observables/no_step: a time-dependent element needs `step`",
        "connectivity/network: a connectivity element is an Integer[N,T] dataset or a "
        "time-dependent element of one",
    ]
    if got != expected:
        fail("selftest: the version-1 marker and layout should break exactly\n  " +
             "\n  ".join(expected) + "\nbut the checker says\n  " + "\n  ".join(got))
    print("check_results: selftest: the H5MD 1.1 checker accepts a conformant file and names "
          f"the {len(expected)} rules the old layout breaks")


# ---- the results file ----------------------------------------------------------------------


def check_marker(path):
    with h5py.File(path, "r") as f:
        claims = []
        f.visit(lambda name: claims.append(name) if name.split("/")[-1] == "h5md" else None)
        if claims:
            fail(f"{path}: an `h5md` group ({claims}) claims H5MD, which the file does not follow")
        if f.attrs.get("format") != FORMAT:
            fail(f"{path}: root `format` is {f.attrs.get('format')!r}, not {FORMAT!r}")
        version = f.attrs.get("format_version")
        if np.asarray(version).dtype.kind not in "iu" or int(version) != FORMAT_VERSION:
            fail(f"{path}: root `format_version` is {version!r}, not the integer "
                 f"{FORMAT_VERSION}")
        if f.attrs.get("creator") != "boxdem" or not f.attrs.get("creator_version"):
            fail(f"{path}: root `creator`/`creator_version` missing")
        # What the layout would break under an H5MD claim: told, not failed on (the decision
        # is documented; a file that came to conform could then claim it again).
        for v in h5md_violations(f):
            print("  not H5MD: " + v)


def _corners(item):
    values = [float(x) for x in item.text.split()]
    if len(values) != 24 or item.get("Dimensions") != "8 3":
        fail(f"a cuboid's geometry is not 8 x 3: {item.text!r}")
    return np.array(values).reshape(8, 3)


def _check_cuboid(grid, lo, hi, what):
    topo = grid.find("Topology")
    if topo.get("TopologyType") != "Hexahedron" or topo.get("NumberOfElements") != "1":
        fail(f"{what}: not one hexahedron")
    if topo.find("DataItem").text.split() != [str(i) for i in range(8)]:
        fail(f"{what}: connectivity is not 0..7")
    c = _corners(grid.find("Geometry/DataItem"))
    want = np.array([[hi[0] if ix else lo[0], hi[1] if iy else lo[1], hi[2] if iz else lo[2]]
                     for iz in (0, 1) for ix, iy in ((0, 0), (1, 0), (1, 1), (0, 1))])
    if not np.allclose(c, want, rtol=0, atol=1e-12):
        fail(f"{what}: corners\n{c}\nnot\n{want}")


def check_xdmf(xdmf_path, h5_name):
    """The document is well-formed XDMF 2, every HDF5 reference names `h5_name` beside it and
    an existing dataset of the stated dimensions, and the box and sleeper are where the file
    says they are."""
    root = ET.parse(xdmf_path).getroot()  # raises on XML that is not well-formed
    if root.tag != "Xdmf" or root.get("Version") != "2.0":
        fail(f"{xdmf_path}: root is {root.tag} {root.attrib}")
    h5_path = os.path.join(os.path.dirname(os.path.abspath(xdmf_path)), h5_name)
    with h5py.File(h5_path, "r") as f:
        refs = 0
        for item in root.iter("DataItem"):
            if item.get("Format") == "XML":
                continue
            if item.get("Format") != "HDF":
                fail(f"{xdmf_path}: a DataItem of format {item.get('Format')}")
            fname, dpath = item.text.strip().split(":", 1)
            if fname != h5_name:
                fail(f"{xdmf_path}: references {fname!r}, not the file beside it {h5_name!r}")
            if dpath not in f or not isinstance(f[dpath], h5py.Dataset):
                fail(f"{xdmf_path}: {dpath} is not a dataset of {h5_name}")
            dims = " ".join(str(d) for d in f[dpath].shape)
            if item.get("Dimensions") != dims:
                fail(f"{xdmf_path}: {dpath} is {dims}, the XML says {item.get('Dimensions')}")
            refs += 1

        box = json.loads(f["parameters/resolved_spec"][()])["bed"]["preparation"]["box"]
        pad = json.loads(f["pad"][()])
        pad_thickness = pad["thickness_m"] if isinstance(pad, dict) else 0.0
        snaps = sorted((f[f"particles/{k}"].attrs["time"],
                        f[f"particles/{k}"].attrs["sleeper_bottom_z_m"] + pad_thickness, k)
                       for k in f["particles"])
        domain = root.find("Domain")
        grids = {g.get("Name"): g for g in domain.findall("Grid")}
        if "box" not in grids or "sleeper" not in grids or "particles" not in grids:
            fail(f"{xdmf_path}: blocks are {sorted(grids)}")
        lx, wy, hz = box["length_x_m"], box["width_y_m"], box["height_z_m"]
        _check_cuboid(grids["box"], (0, 0, 0), (lx, wy, hz), "box")
        sleepers = grids["sleeper"].findall("Grid")
        particles = grids["particles"].findall("Grid")
        if len(sleepers) != len(snaps) or len(particles) != len(snaps):
            fail(f"{xdmf_path}: {len(sleepers)} sleepers, {len(particles)} particle grids for "
                 f"{len(snaps)} snapshots")
        sx, sy, sz = box["sleeper_x_m"], box["sleeper_y_m"], box["sleeper_z_m"]
        for (t, face, label), s, p in zip(snaps, sleepers, particles):
            for g in (s, p):
                if float(g.find("Time").get("Value")) != t:
                    fail(f"{xdmf_path}: {g.get('Name')} at t = {g.find('Time').get('Value')}, "
                         f"the snapshot {label} at {t}")
            _check_cuboid(s, ((lx - sx) / 2, (wy - sy) / 2, face),
                          ((lx + sx) / 2, (wy + sy) / 2, face + sz), f"sleeper at {label}")
    if refs == 0:
        fail(f"{xdmf_path}: no HDF5 references")
    print(f"check_results: {xdmf_path}: {refs} references to {h5_name}, box and "
          f"{len(snaps)} sleeper positions")


# Run by pvpython: prints "time|block|points|cells|first cell type" for every block and time.
PARAVIEW_SCRIPT = """
import sys
from paraview import simple, servermanager
r = simple.XDMFReader(FileNames=[sys.argv[1]])
r.UpdatePipelineInformation()
for t in r.TimestepValues:
    r.UpdatePipeline(t)
    d = servermanager.Fetch(r)
    it = d.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        b = it.GetCurrentDataObject()
        kind = b.GetCellType(0) if b.GetNumberOfCells() else -1
        print("%r|%s|%d|%d|%d" % (t, it.GetCurrentMetaData().Get(d.NAME()),
                                  b.GetNumberOfPoints(), b.GetNumberOfCells(), kind))
        it.GoToNextItem()
"""


def check_paraview(xdmf_path, h5_path, folder):
    """Where ParaView is installed (Debian's paraview and python3-paraview; not a dependency of
    the project), its legacy XDMF Reader must open the sidecar: every block at every time."""
    pvpython = "/usr/bin/pvpython"
    if not os.path.exists(pvpython):
        print("check_results: no pvpython, ParaView's reader not tried")
        return
    script = os.path.join(folder, "paraview_check.py")
    with open(script, "w") as out:
        out.write(PARAVIEW_SCRIPT)
    # Run from elsewhere, so that the references resolve against the document's folder alone.
    got = subprocess.run(
        [pvpython, "--force-offscreen-rendering", script, os.path.abspath(xdmf_path)],
        capture_output=True, text=True, cwd="/", timeout=120)
    rows = sorted(line.split("|") for line in got.stdout.splitlines() if line.count("|") == 4)
    with h5py.File(h5_path, "r") as f:
        want = []
        for k in f["particles"]:
            t = repr(float(f[f"particles/{k}"].attrs["time"]))
            pebbles = f[f"particles/{k}/pebble_radius"].shape[0]
            lines = f[f"connectivity/{k}/line_connectivity"].shape[0]
            want += [[t, "box", "8", "1", "12"], [t, "sleeper", "8", "1", "12"],  # hexahedra
                     [t, "particles", str(pebbles), str(pebbles), "2"]]  # a poly-vertex
            if lines:
                want.append([t, "contacts", str(2 * lines), str(lines), "4"])  # poly-lines
    if rows != sorted(want):
        fail(f"ParaView's XDMF Reader read {rows}, expected {sorted(want)}\n{got.stderr}")
    print(f"check_results: ParaView's XDMF Reader opens {xdmf_path}: {len(rows)} blocks")


def run(boxdem, folder):
    spec = os.path.join(folder, "spec.json")
    with open(spec, "w") as out:
        json.dump({"preset": "tiny", "cycles": 1}, out)
    os.mkdir(os.path.join(folder, "sub"))
    result = os.path.join(folder, "sub", "out.h5")
    subprocess.run([boxdem, "run", spec, "-o", result, "--threads", "1", "--quiet"],
                   check=True, stdout=subprocess.DEVNULL, cwd=folder)
    check_marker(result)
    check_xdmf(result + ".xdmf", "out.h5")
    check_paraview(result + ".xdmf", result, folder)


def main(argv):
    if len(argv) == 3 and argv[1] == "run":
        with tempfile.TemporaryDirectory(prefix="boxdem-results-") as folder:
            selftest(folder)
            run(argv[2], folder)
    elif len(argv) == 4 and argv[1] == "xdmf":
        check_xdmf(argv[2], argv[3])
        with tempfile.TemporaryDirectory(prefix="boxdem-results-") as folder:
            h5 = os.path.join(os.path.dirname(os.path.abspath(argv[2])), argv[3])
            check_paraview(argv[2], h5, folder)
    elif len(argv) == 2 and argv[1] == "selftest":
        with tempfile.TemporaryDirectory(prefix="boxdem-results-") as folder:
            selftest(folder)
    else:
        print(__doc__)
        return 2
    print("check_results: ok")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
