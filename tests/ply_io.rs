//! PLY reader and writer: encodings, numeric types, extra properties and elements, and errors.

use imlove::geometry::PointCloud;
use imlove::io::ply::{encode_ply, read_ply, write_ply};
use ply_rs_bw::ply::Encoding;

fn write(dir: &tempfile::TempDir, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn header(format: &str, n: usize, props: &str) -> Vec<u8> {
    format!("ply\nformat {format} 1.0\ncomment made by a test\nelement vertex {n}\n{props}end_header\n").into_bytes()
}

#[test]
fn ascii_with_extra_properties_and_faces() {
    let dir = tempfile::tempdir().unwrap();
    let text = "ply\nformat ascii 1.0\ncomment hello\nobj_info scanner x\nelement vertex 3\nproperty float x\n\
                property float y\nproperty float z\nproperty float nx\nproperty uchar red\nproperty uchar green\n\
                property uchar blue\nproperty float intensity\nelement face 1\nproperty list uchar int vertex_indices\n\
                end_header\n0 0 0 1 10 20 30 0.5\n1 0 0 1 40 50 60 0.5\n0 1 0.5 1 70 80 90 0.5\n3 0 1 2\n";
    let c = read_ply(&write(&dir, "a.ply", text.as_bytes())).unwrap();
    assert_eq!(c.points, vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.5]]);
    assert_eq!(c.colors.unwrap()[2], [70, 80, 90]);
}

#[test]
fn binary_little_and_big_endian_double_and_float() {
    let dir = tempfile::tempdir().unwrap();
    let pts = [[1.5f64, -2.0, 3.25], [1e-3, 4.0, -5.5]];
    for (fmt, big) in [("binary_little_endian", false), ("binary_big_endian", true)] {
        // double coordinates
        let mut b = header(fmt, 2, "property double x\nproperty double y\nproperty double z\n");
        for p in pts {
            for v in p {
                b.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
            }
        }
        let c = read_ply(&write(&dir, "d.ply", &b)).unwrap();
        assert_eq!(c.points[0], [1.5, -2.0, 3.25], "{fmt}");
        assert_eq!(c.points[1], [1e-3, 4.0, -5.5], "{fmt}");
        assert!(c.colors.is_none());
        // float coordinates with an extra int property in between
        let mut b = header(fmt, 2, "property float x\nproperty int id\nproperty float y\nproperty float z\n");
        for (k, p) in pts.iter().enumerate() {
            let put = |b: &mut Vec<u8>, v: f32| b.extend_from_slice(&if big { v.to_be_bytes() } else { v.to_le_bytes() });
            put(&mut b, p[0] as f32);
            b.extend_from_slice(&if big { (k as i32).to_be_bytes() } else { (k as i32).to_le_bytes() });
            put(&mut b, p[1] as f32);
            put(&mut b, p[2] as f32);
        }
        let c = read_ply(&write(&dir, "f.ply", &b)).unwrap();
        assert_eq!(c.points[1], [1e-3, 4.0, -5.5], "{fmt}");
    }
}

#[test]
fn face_element_before_vertices_is_read_through() {
    let dir = tempfile::tempdir().unwrap();
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list uchar int vertex_indices\n\
                  element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
        .to_vec();
    b.push(3);
    for i in [0i32, 0, 0] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    for v in [7.0f32, 8.0, 9.0] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(read_ply(&write(&dir, "f.ply", &b)).unwrap().points, vec![[7.0, 8.0, 9.0]]);
}

#[test]
fn writer_round_trips_in_every_encoding() {
    let cloud = PointCloud::with_colors(vec![[0.1, 0.2, 0.3], [-1e4, 2.5e-7, 3.0]], vec![[1, 2, 3], [4, 5, 6]]);
    let dir = tempfile::tempdir().unwrap();
    for enc in [Encoding::Ascii, Encoding::BinaryLittleEndian, Encoding::BinaryBigEndian] {
        let bytes = encode_ply(&cloud, &[], enc).unwrap();
        let back = read_ply(&write(&dir, "r.ply", &bytes)).unwrap();
        assert_eq!(back, cloud, "{enc:?}");
    }
    let plain = PointCloud::new(vec![[1.0, 2.0, 3.0]]);
    let p = dir.path().join("plain.ply");
    write_ply(&p, &plain).unwrap();
    assert_eq!(read_ply(&p).unwrap(), plain);
}

#[test]
fn bad_files_give_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.ply", vec![], "header"),
        ("text.ply", b"hello world\n".to_vec(), "header"),
        ("noxyz.ply", header("ascii", 1, "property float x\nproperty float y\n"), "'z'"),
        ("novertex.ply", b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n".to_vec(), "vertex"),
        (
            "short.ply",
            [header("ascii", 2, "property float x\nproperty float y\nproperty float z\n"), b"1 2 3\n4 5\n".to_vec()].concat(),
            "malformed",
        ),
        (
            "trunc.ply",
            [header("binary_little_endian", 3, "property float x\nproperty float y\nproperty float z\n"), vec![0u8; 20]].concat(),
            "truncated",
        ),
        (
            "missing-rows.ply",
            [header("ascii", 3, "property float x\nproperty float y\nproperty float z\n"), b"1 2 3\n".to_vec()].concat(),
            "truncated",
        ),
    ];
    for (name, bytes, needle) in cases {
        let p = write(&dir, name, &bytes);
        let e = read_ply(&p).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
        assert!(e.contains(needle), "{name}: expected '{needle}' in: {e}");
        assert!(!e.contains('\n'), "{name}: multi-line error: {e}");
    }
    let e = read_ply(&dir.path().join("nope.ply")).unwrap_err().to_string();
    assert!(e.contains("nope.ply"), "{e}");
}

#[test]
fn nan_points_are_read_then_dropped_with_a_count() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = header("binary_little_endian", 3, "property float x\nproperty float y\nproperty float z\n");
    for v in [1.0f32, 2.0, 3.0, f32::NAN, 0.0, 0.0, 4.0, f32::INFINITY, 6.0] {
        text.extend_from_slice(&v.to_le_bytes());
    }
    let mut c = read_ply(&write(&dir, "nan.ply", &text)).unwrap();
    assert_eq!(c.len(), 3);
    assert_eq!(c.retain_finite(), 2);
    assert_eq!(c.points, vec![[1.0, 2.0, 3.0]]);
}
