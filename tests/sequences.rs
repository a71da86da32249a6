//! Sequence readers on the real shared frames (7-Scenes, TUM, Redwood) and on broken copies.

mod common;

use common::*;
use imlove::data::triplets::{build, Protocol, TripletFrames};
use imlove::geometry::se3::RigidExt;
use imlove::io::sequence::redwood::PRIMESENSE_DEFAULT;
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

#[test]
fn real_data_tum_reader_reads_rgbd_assoc_txt_without_rgb_txt() {
    // tum-fr1-rpy-0-349 has rgbd_assoc.txt and groundtruth.txt only: detected as TUM all the same.
    let root = tum_rpy();
    let k = parse_intrinsics("517.3,516.5,318.6,255.3,640,480").unwrap();
    let seq = Sequence::open(&root, &OpenOptions { intrinsics: Some(k), ..Default::default() }).unwrap();
    assert_eq!(seq.layout, Layout::Tum);
    let listed = std::fs::read_to_string(root.join("rgbd_assoc.txt")).unwrap();
    let listed: Vec<&str> = listed.lines().filter(|l| !l.trim().is_empty() && !l.starts_with('#')).collect();
    assert_eq!(listed.len(), 350);
    assert_eq!(seq.frames.len(), listed.len());
    let first: Vec<&str> = listed[0].split_whitespace().collect();
    assert!(seq.frames[0].color.ends_with(first[1]) && seq.frames[0].depth.ends_with(first[3]), "{:?}", seq.frames[0]);
    // Both ends of the excerpt have a ground-truth pose and load.
    for id in [0, 349] {
        let f = seq.load_frame(id).unwrap();
        assert_eq!((f.depth.width, f.color.width()), (640, 640));
    }
}

#[test]
fn real_data_redwood_reader_lists_frames_with_poses_that_overlap() {
    let seq = Sequence::open(&livingroom(), &OpenOptions::default()).unwrap();
    assert_eq!(seq.layout, Layout::Redwood);
    assert_eq!(seq.frames.len(), 211);
    assert_eq!((seq.frames[0].id, seq.frames[210].id), (0, 210));
    assert_eq!(seq.depth_scale, 1000.0);
    let k = seq.depth_intrinsics;
    assert_eq!((k.fx, k.fy, k.cx, k.cy, k.width, k.height), (525.0, 525.0, 319.5, 239.5, 640, 480));
    let (a, b) = (seq.load_frame(0).unwrap(), seq.load_frame(30).unwrap());
    // The trajectory starts at the identity; 30 frames later the camera has turned (README: about 20 degrees).
    assert!(a.pose.rotation.angle() < 1e-6 && a.pose.translation.vector.norm() < 1e-6);
    let angle = (b.pose.inverse() * a.pose).rotation.angle().to_degrees();
    assert!((5.0..60.0).contains(&angle), "frames 0 and 30 rotate {angle} degrees");
    // Back-projected and moved by their poses, the two clouds overlap (README: 40-60% at any gap).
    let t = build(&seq, &Protocol { gap: 30, image_offset: 15, ..Default::default() }, TripletFrames { p: 0, i: 15, q: 30 }).unwrap();
    let o = t.meta().overlap;
    assert!(o.p.min(o.q) > 0.25, "overlap of frames 0 and 30: {o:?}");
    // --intrinsics replaces the PrimeSense default.
    let k2 = parse_intrinsics("500,500,320,240,640,480").unwrap();
    let seq2 = Sequence::open(&livingroom(), &OpenOptions { intrinsics: Some(k2), ..Default::default() }).unwrap();
    assert_eq!((seq2.color_intrinsics.fx, seq2.depth_intrinsics.cx), (500.0, 320.0));
    assert_eq!(PRIMESENSE_DEFAULT.fx, 525.0);
}

#[test]
fn redwood_layout_is_detected_and_a_bad_trajectory_named_with_its_line() {
    let dir = tempfile::tempdir().unwrap();
    for d in ["image", "depth"] {
        std::fs::create_dir(dir.path().join(d)).unwrap();
    }
    for n in ["00000", "00001"] {
        std::fs::write(dir.path().join(format!("image/{n}.jpg")), b"").unwrap();
        std::fs::write(dir.path().join(format!("depth/{n}.png")), b"").unwrap();
    }
    // Without trajectory.log it is no known layout.
    let e = Sequence::open(dir.path(), &OpenOptions::default()).unwrap_err().to_string();
    assert!(e.contains("unknown layout") && e.contains("trajectory.log"), "{e}");
    // One pose: frame 0 has it, frame 1 says which file lacks its pose.
    std::fs::write(dir.path().join("trajectory.log"), "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").unwrap();
    let seq = Sequence::open(dir.path(), &OpenOptions::default()).unwrap();
    assert_eq!((seq.layout, seq.frames.len()), (Layout::Redwood, 2));
    let e = seq.load_frame(1).err().unwrap().to_string();
    assert!(e.contains("trajectory.log has no pose for depth image 00001"), "{e}");
    // A malformed trajectory: one line naming the file and the line.
    std::fs::write(dir.path().join("trajectory.log"), "0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n1 1 2\n1 0 0\n").unwrap();
    let e = Sequence::open(dir.path(), &OpenOptions::default()).unwrap_err().to_string();
    assert!(e.contains("trajectory.log") && e.contains("line 7:") && !e.contains('\n'), "{e}");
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
