"""Minimal PLY reader: vertex x,y,z (+ optional red,green,blue); binary (LE/BE) or ascii."""
from __future__ import annotations

import numpy as np

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def read_ply(path):
    """Returns (xyz float32 [n,3], rgb uint8 [n,3] or None)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise ValueError(f"{path}: not a PLY file")
    nl = data.find(b"\n", end)
    header = data[:end].decode("ascii", "replace").splitlines()
    body = data[nl + 1:]
    fmt = None
    elements = []  # (name, count, [(prop, type)] or list marker)
    for line in header:
        tok = line.split()
        if not tok:
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            elements.append([tok[1], int(tok[2]), []])
        elif tok[0] == "property":
            if tok[1] == "list":
                elements[-1][2].append((tok[4], ("list", tok[2], tok[3])))
            else:
                elements[-1][2].append((tok[2], tok[1]))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise ValueError(f"{path}: unsupported PLY format {fmt}")
    vert = None
    if fmt == "ascii":
        lines = body.decode("ascii").split("\n")
        pos = 0
        for name, count, props in elements:
            if name == "vertex":
                rows = [lines[pos + i].split() for i in range(count)]
                names = [p[0] for p in props]
                arr = np.array(rows, dtype=np.float64).reshape(count, len(names))
                vert = {n: arr[:, i] for i, n in enumerate(names)}
                break
            pos += count
    else:
        endian = "<" if fmt == "binary_little_endian" else ">"
        offset = 0
        for name, count, props in elements:
            if any(isinstance(t, tuple) for _, t in props):
                if name == "vertex":
                    raise ValueError("list properties in vertex element are not supported")
                break  # elements after vertex are ignored
            dt = np.dtype([(p, endian + _TYPES[t]) for p, t in props])
            if name == "vertex":
                arr = np.frombuffer(body, dtype=dt, count=count, offset=offset)
                vert = {p: arr[p] for p, _ in props}
                break
            offset += dt.itemsize * count
    if vert is None:
        raise ValueError(f"{path}: no vertex element")
    xyz = np.stack([vert["x"], vert["y"], vert["z"]], axis=1).astype(np.float32)
    rgb = None
    if all(c in vert for c in ("red", "green", "blue")):
        rgb = np.stack([vert["red"], vert["green"], vert["blue"]], axis=1).astype(np.uint8)
    return xyz, rgb


def write_ply(path, xyz, rgb=None, ascii=False):
    """Writer used by tests only (same layout as the Rust writer)."""
    xyz = np.asarray(xyz, np.float32)
    n = len(xyz)
    hdr = ["ply", "format " + ("ascii 1.0" if ascii else "binary_little_endian 1.0"),
           f"element vertex {n}", "property float x", "property float y", "property float z"]
    if rgb is not None:
        hdr += ["property uchar red", "property uchar green", "property uchar blue"]
    hdr.append("end_header")
    with open(path, "wb") as f:
        f.write(("\n".join(hdr) + "\n").encode())
        if ascii:
            for i in range(n):
                row = [repr(float(v)) for v in xyz[i]]
                if rgb is not None:
                    row += [str(int(v)) for v in rgb[i]]
                f.write((" ".join(row) + "\n").encode())
        else:
            fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
            if rgb is not None:
                fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
            arr = np.empty(n, dtype=fields)
            arr["x"], arr["y"], arr["z"] = xyz[:, 0], xyz[:, 1], xyz[:, 2]
            if rgb is not None:
                arr["red"], arr["green"], arr["blue"] = rgb[:, 0], rgb[:, 1], rgb[:, 2]
            f.write(arr.tobytes())
