import numpy as np

from imlove.ply import read_ply, write_ply


def test_ply_roundtrip(tmp_path):
    rng = np.random.default_rng(0)
    xyz = rng.normal(size=(50, 3)).astype(np.float32)
    rgb = rng.integers(0, 256, size=(50, 3)).astype(np.uint8)
    for ascii in (False, True):
        p = tmp_path / f"c{ascii}.ply"
        write_ply(p, xyz, rgb, ascii=ascii)
        x2, c2 = read_ply(p)
        assert np.allclose(x2, xyz, atol=1e-6) and np.array_equal(c2, rgb)
    write_ply(tmp_path / "n.ply", xyz)
    x3, c3 = read_ply(tmp_path / "n.ply")
    assert np.array_equal(x3, xyz) and c3 is None


def test_ply_rust_layout(tmp_path):
    # layout written by the Rust CLI: binary LE, float x,y,z + uchar r,g,b, extra comment lines
    xyz = np.array([[1, 2, 3], [4, 5, 6]], np.float32)
    hdr = (b"ply\nformat binary_little_endian 1.0\ncomment imlove\nelement vertex 2\nproperty float x\n"
           b"property float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
           b"end_header\n")
    arr = np.zeros(2, dtype=[("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("r", "u1"), ("g", "u1"), ("b", "u1")])
    arr["x"], arr["y"], arr["z"] = xyz.T
    arr["r"] = [10, 20]
    (tmp_path / "r.ply").write_bytes(hdr + arr.tobytes())
    x, c = read_ply(tmp_path / "r.ply")
    assert np.array_equal(x, xyz) and list(c[:, 0]) == [10, 20]
