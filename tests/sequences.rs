//! Sequence readers on the real shared frames (7-Scenes, TUM) and on broken copies.

mod common;

use common::*;
use imlove::geometry::se3::RigidExt;
use imlove::io::sequence::{parse_intrinsics, Layout, OpenOptions, Sequence};

#[test]
fn real_data_7scenes_reader_lists_frames_intrinsics_and_poses() {
    let seq = Sequence::open(&redkitchen(), &OpenOptions::default()).unwrap();
    assert_eq!(seq.layout, Layout::SevenScenes);
    assert_eq!(seq.frames.len(), 750);
    assert_eq!((seq.frames[0].id, seq.frames[749].id), (250, 999));
    let k = seq.depth_intrinsics;
    assert_eq!((k.fx, k.fy, k.cx, k.cy, k.width, k.height), (585.0, 585.0, 320.0, 240.0, 640, 480));
    let f = seq.load_frame(250).unwrap();
    // The first row of frame 250's camera-to-world pose, as in its file.
    let m = f.pose.to_rows();
    assert!((m[0][0] - 0.99446541).abs() < 1e-3 && (m[0][3] + 0.39104807).abs() < 1e-9);
    assert_eq!((f.depth.width, f.color.width()), (640, 640));
    // Depth in millimetres: a kitchen seen from a metre or two.
    let valid: Vec<f32> = (0..480).flat_map(|r| (0..640).map(move |c| (c, r))).filter_map(|(c, r)| f.depth.metres(c, r)).collect();
    let mean = valid.iter().sum::<f32>() / valid.len() as f32;
    assert!(valid.len() > 200_000 && (0.5..4.0).contains(&mean), "{} valid, mean {mean}", valid.len());
}

#[test]
fn real_data_tum_reader_associates_and_interpolates_poses() {
    let k = parse_intrinsics("517.3,516.5,318.6,255.3,640,480").unwrap();
    let opts = OpenOptions { intrinsics: Some(k), ..Default::default() };
    let seq = Sequence::open(&tum_desk(), &opts).unwrap();
    assert_eq!(seq.layout, Layout::Tum);
    assert_eq!(seq.depth_scale, 5000.0);
    assert!(seq.frames.len() >= 9);
    // The first association of associate.txt.
    assert!(seq.frames[0].color.ends_with("rgb/1305031453.359684.png"));
    assert!(seq.frames[0].depth.ends_with("depth/1305031453.374112.png"));
    let mut prev: Option<imlove::geometry::Rigid> = None;
    for id in 0..9 {
        let f = seq.load_frame(id).unwrap();
        // Consecutive frames at 30 Hz move a few centimetres at most.
        if let Some(p) = prev {
            let d = (f.pose.translation.vector - p.translation.vector).norm();
            assert!(d < 0.1, "frame {id} jumped {d} m");
        }
        prev = Some(f.pose);
    }
    // Without intrinsics the reader says what it needs.
    let e = Sequence::open(&tum_desk(), &OpenOptions::default()).unwrap_err().to_string();
    assert!(e.contains("--intrinsics"), "{e}");
    // Frames listed but not shipped in this 9-frame excerpt fail with the file's name.
    let e = seq.load_frame(20).err().unwrap().to_string();
    assert!(e.contains(".png"), "{e}");
}

#[test]
fn real_data_tum_reader_associates_without_associate_txt() {
    let dir = tempfile::tempdir().unwrap();
    let src = tum_desk();
    for f in ["rgb.txt", "depth.txt", "groundtruth.txt"] {
        std::fs::copy(src.join(f), dir.path().join(f)).unwrap();
    }
    let k = parse_intrinsics("517.3,516.5,318.6,255.3,640,480").unwrap();
    let seq = Sequence::open(dir.path(), &OpenOptions { intrinsics: Some(k), ..Default::default() }).unwrap();
    let expected = std::fs::read_to_string(src.join("associate.txt")).unwrap();
    let first: Vec<&str> = expected.lines().next().unwrap().split_whitespace().collect();
    let f = seq.frames.iter().find(|f| f.color.ends_with(first[1])).expect("first association found");
    assert!(f.depth.ends_with(first[3]), "{:?}", f.depth);
}

/// Copies frames `ids` of redkitchen into a temporary 7-Scenes folder.
fn copy_frames(ids: &[usize]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let src = redkitchen();
    std::fs::copy(src.join("camera-intrinsics.txt"), dir.path().join("camera-intrinsics.txt")).unwrap();
    for id in ids {
        for ext in ["color.jpg", "depth.png", "pose.txt"] {
            let n = format!("frame-{id:06}.{ext}");
            std::fs::copy(src.join(&n), dir.path().join(&n)).unwrap();
        }
    }
    dir
}

#[test]
fn real_data_broken_frames_are_reported_with_the_file() {
    let dir = copy_frames(&[250, 251, 252, 253]);
    let seq = Sequence::open(dir.path(), &OpenOptions::default()).unwrap();
    // NaN pose
    std::fs::write(dir.path().join("frame-000250.pose.txt"), "1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").unwrap();
    let e = seq.load_frame(250).err().unwrap().to_string();
    assert!(e.contains("frame-000250.pose.txt") && e.contains("NaN"), "{e}");
    // Non-rigid pose
    std::fs::write(dir.path().join("frame-000251.pose.txt"), "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").unwrap();
    let e = seq.load_frame(251).err().unwrap().to_string();
    assert!(e.contains("frame-000251.pose.txt") && e.contains("orthonormal"), "{e}");
    // Wrongly sized depth
    let small = image::ImageBuffer::<image::Luma<u16>, _>::from_pixel(320, 240, image::Luma([1000u16]));
    small.save(dir.path().join("frame-000252.depth.png")).unwrap();
    let e = seq.load_frame(252).err().unwrap().to_string();
    assert!(e.contains("frame-000252.depth.png") && e.contains("320x240"), "{e}");
    // Unreadable depth
    std::fs::write(dir.path().join("frame-000253.depth.png"), b"not a png").unwrap();
    let e = seq.load_frame(253).err().unwrap().to_string();
    assert!(e.contains("frame-000253.depth.png"), "{e}");
    // A frame that is not there at all
    let e = seq.load_frame(260).err().unwrap().to_string();
    assert!(e.contains("frame 260 is missing"), "{e}");
}

#[test]
fn unknown_layout_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("readme.txt"), "x").unwrap();
    let e = Sequence::open(dir.path(), &OpenOptions::default()).unwrap_err().to_string();
    assert!(e.contains("unknown layout"), "{e}");
}
