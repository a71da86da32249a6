//! The triplet protocol on real frames and on synthetic sequences with exact ground truth:
//! labels agree with independent checks, the format is complete, bad input is reported.

mod common;

use common::*;
use imlove::data::triplets::{build, plan, DatasetManifest, Protocol, TripletFolder};
use imlove::geometry::sampling::dist_sq;
use imlove::geometry::se3::RigidExt;
use imlove::io::image::read_depth;
use imlove::io::sequence::{OpenOptions, Sequence};

/// Independent checks of a built triplet's labels.
fn check_labels(seq: &Sequence, t: &imlove::data::triplets::Triplet, radius: f32, tol: f32) -> (f64, f64) {
    // Overlap, by brute force: every point labelled 1 has a Q point within the radius after T,
    // every point labelled 0 has none.
    let moved = t.gt.apply_all(&t.p.points);
    for (k, p) in moved.iter().enumerate().step_by(7) {
        let near = t.q.points.iter().any(|q| dist_sq(p, q) <= radius * radius);
        assert_eq!(near as u8, t.p_overlap[k], "P point {k}");
    }
    // Frustum, by projecting into I with the colour camera and checking I's depth map.
    let ck = &seq.color_intrinsics;
    let depth_i = read_depth(&seq.frame(t.frames.i).unwrap().depth, seq.depth_scale, None).unwrap();
    for (k, p) in t.p.points.iter().enumerate().step_by(5) {
        let c = t.i_from_p.apply(*p);
        let expected = if c[2] <= 0.0 {
            0
        } else {
            let (u, v) = (ck.fx * c[0] as f64 / c[2] as f64 + ck.cx, ck.fy * c[1] as f64 / c[2] as f64 + ck.cy);
            let (col, row) = (u.round(), v.round());
            if col < 0.0 || row < 0.0 || col >= ck.width as f64 || row >= ck.height as f64 {
                0
            } else {
                match depth_i.metres(col as u32, row as u32) {
                    Some(d) => (c[2] <= d + tol) as u8,
                    None => 1,
                }
            }
        };
        assert_eq!(expected, t.p_frustum[k], "frustum of P point {k}");
    }
    // Overlap points seen from Q's camera lie on Q's depth surface (a check of the pose
    // convention that does not use the labels' own code).
    let depth_q = read_depth(&seq.frame(t.frames.q).unwrap().depth, seq.depth_scale, None).unwrap();
    let dk = &seq.depth_intrinsics;
    let (mut on_surface, mut seen) = (0usize, 0usize);
    for (k, p) in moved.iter().enumerate() {
        if t.p_overlap[k] == 0 {
            continue;
        }
        let Some((u, v, z)) = dk.project(*p) else { continue };
        let Some((c, r)) = dk.pixel_inside(u, v) else { continue };
        // The closest depth in the 3x3 pixels around the projection (voxel centres sit between pixels).
        let mut best = f32::INFINITY;
        for (dc, dr) in (-1i64..=1).flat_map(|a| (-1i64..=1).map(move |b| (a, b))) {
            let (cc, rr) = (c as i64 + dc, r as i64 + dr);
            if cc >= 0 && rr >= 0 && cc < dk.width as i64 && rr < dk.height as i64 {
                if let Some(d) = depth_q.metres(cc as u32, rr as u32) {
                    best = best.min((z as f32 - d).abs());
                }
            }
        }
        if best.is_finite() {
            seen += 1;
            on_surface += (best < 0.05) as usize;
        }
    }
    let frac = on_surface as f64 / seen.max(1) as f64;
    let ratio = t.p_overlap.iter().map(|&l| l as f64).sum::<f64>() / t.p_overlap.len() as f64;
    (frac, ratio)
}

#[test]
fn real_data_redkitchen_gap_100_labels_agree_with_independent_checks() {
    let seq = Sequence::open(&redkitchen(), &OpenOptions::default()).unwrap();
    let protocol = Protocol { stride: 150, ..Protocol::default() };
    let planned = plan(&seq, &protocol);
    assert_eq!(planned.len(), 5); // p = 250, 400, 550, 700, 850
    assert_eq!((planned[0].p, planned[0].i, planned[0].q), (250, 300, 350));
    let mut ratios = Vec::new();
    for f in planned {
        let t = build(&seq, &protocol, f).unwrap();
        let (on_surface, ratio) = check_labels(&seq, &t, protocol.overlap_radius, protocol.frustum_depth_tolerance);
        eprintln!("{} on_surface {on_surface:.3} ratio {ratio:.3}", f.name());
        // 7-Scenes poses and depth carry centimetre errors: most, not all, overlap points sit within 5 cm.
        assert!(on_surface > 0.7, "triplet {}: only {on_surface:.2} of overlap points on Q's surface", f.name());
        ratios.push(ratio);
        // P_I's pixels are the projections of its points into I.
        let ck = &seq.color_intrinsics;
        for (x, px) in t.pi.iter().zip(&t.pi_pixels).step_by(97) {
            let (u, v, _) = ck.project(*x).unwrap();
            assert!((u as f32 - px[0]).abs() < 1e-3 && (v as f32 - px[1]).abs() < 1e-3);
        }
    }
    ratios.sort_by(f64::total_cmp);
    // The shared README: gap-100 overlaps are mostly 10% to 60%.
    assert!((0.1..0.7).contains(&ratios[2]), "median overlap {ratios:?}");
}

#[test]
fn synthetic_sequence_has_exact_ground_truth_and_consistent_labels() {
    // Ideal depth (the true depth to the millimetre) and with the sensor model (noise growing
    // with distance, holes): the same label checks, the surface check allowing for the noise.
    for (extra, min_on_surface) in [(&["--ideal-depth"][..], 0.98), (&[][..], 0.98)] {
        let dir = tempfile::tempdir().unwrap();
        let seq_dir = dir.path().join("seq");
        small_synth_with(&seq_dir, 11, extra);
        let seq = Sequence::open(&seq_dir, &OpenOptions::default()).unwrap();
        assert_eq!(seq.layout, imlove::io::sequence::Layout::Synthetic);
        let protocol = Protocol { gap: 20, image_offset: 10, stride: 10, voxel_size: 0.02, ..Protocol::default() };
        let planned = plan(&seq, &protocol);
        assert_eq!(planned.len(), 3);
        for f in planned {
            let t = build(&seq, &protocol, f).unwrap();
            let (on_surface, ratio) = check_labels(&seq, &t, protocol.overlap_radius, protocol.frustum_depth_tolerance);
            eprintln!("{extra:?} {} on_surface {on_surface:.4} ratio {ratio:.3}", f.name());
            // Exact poses: (nearly) all overlap points lie on Q's surface.
            assert!(on_surface > min_on_surface, "{extra:?} {}: {on_surface}", f.name());
            assert!((0.2..0.95).contains(&ratio), "{extra:?} {}: overlap {ratio}", f.name());
        }
    }
}

/// `imlove make-triplets` at gap 20 from `seq` into `out` with `extra` flags; its manifest.
fn make_triplets(seq: &std::path::Path, out: &std::path::Path, extra: &[&str]) -> DatasetManifest {
    let mut args = vec!["-q", "make-triplets", "--root", seq.to_str().unwrap(), "--out", out.to_str().unwrap(), "--gap", "20"];
    args.extend_from_slice(extra);
    let o = imlove(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    DatasetManifest::read(out).unwrap()
}

#[test]
fn make_triplets_writes_complete_folders_and_a_manifest() {
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    small_synth(&seq_dir, 2);
    let out = dir.path().join("triplets");
    let m = make_triplets(&seq_dir, &out, &["--stride", "10"]);
    assert_eq!(m.triplets, vec!["000000_000010_000020", "000010_000020_000030", "000020_000030_000040"]);
    for name in &m.triplets {
        let t = TripletFolder::read(&out.join(name)).unwrap();
        assert_eq!(t.p_overlap.len(), t.p.len());
        assert_eq!(t.q_frustum.len(), t.q.len());
        // gt.txt round-trips the transform that meta.json holds.
        let rows = t.gt.to_rows();
        for (row, want) in rows.iter().zip(&t.meta.gt) {
            for (x, y) in row.iter().zip(want) {
                assert!((x - y).abs() < 1e-12);
            }
        }
        for f in ["I.png", "PI.npy", "PI_pixels.npy"] {
            assert!(out.join(name).join(f).is_file(), "{name}/{f}");
        }
    }
    // The same seed renders the same files.
    let again = dir.path().join("seq2");
    small_synth(&again, 2);
    for f in ["frame-000007.color.png", "frame-000007.depth.png", "frame-000007.pose.txt"] {
        assert_eq!(std::fs::read(seq_dir.join(f)).unwrap(), std::fs::read(again.join(f)).unwrap(), "{f}");
    }
}

#[test]
fn bad_frames_stop_the_run_or_are_skipped_with_a_report() {
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    small_synth(&seq_dir, 4);
    std::fs::remove_file(seq_dir.join("frame-000020.depth.png")).unwrap();
    std::fs::write(seq_dir.join("frame-000035.pose.txt"), "1 0 0 0\n0 1 0 0\n0 0 1 0\n").unwrap();
    let out = dir.path().join("t");
    let args = [
        "make-triplets",
        "--root",
        seq_dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--gap",
        "20",
        "--stride",
        "5",
        "--jobs",
        "1",
    ];
    let o = imlove(&args);
    assert_one_line_error(&o, "frame 20 is missing");
    // Nothing half-written under a final name, and no manifest claiming completeness.
    assert!(!out.join("manifest.json").exists());
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.starts_with(".tmp"), "temporary folder left: {name}");
        if !name.starts_with('.') {
            assert!(out.join(&name).join("meta.json").is_file(), "incomplete folder {name}");
        }
    }
    let mut skip = args.to_vec();
    skip.push("--skip-bad");
    let o = imlove(&skip);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("skipped 4 triplets"), "{err}");
    assert!(err.contains("frame-000035.pose.txt") && err.contains("expected 16 numbers"), "{err}");
    let m = DatasetManifest::read(&out).unwrap();
    assert_eq!(m.triplets, vec!["000005_000015_000025".to_string()]);
    assert_eq!(m.skipped.len(), 4);
}

#[test]
fn synthetic_walk_gives_gap_100_triplets_at_the_papers_overlap() {
    // The default hand-held walk, 300 frames at 160x120: most gap-100 triplets overlap by the
    // paper's 15-40%.
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    let out = dir.path().join("t");
    let s = |a: &str| a.to_string();
    let run = |args: Vec<String>| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = imlove(&args);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let seq_s = seq.to_str().unwrap().to_string();
    run(vec![
        s("-q"),
        s("synth"),
        s("--out"),
        seq_s.clone(),
        s("--seed"),
        s("1"),
        s("--frames"),
        s("301"),
        s("--width"),
        s("160"),
        s("--height"),
        s("120"),
    ]);
    run(vec![s("-q"), s("make-triplets"), s("--root"), seq_s, s("--out"), s(out.to_str().unwrap()), s("--stride"), s("10")]);
    let m = DatasetManifest::read(&out).unwrap();
    assert_eq!(m.triplets.len(), 21);
    let mut ratios: Vec<f64> = m
        .triplets
        .iter()
        .map(|n| {
            let t = TripletFolder::read(&out.join(n)).unwrap();
            (t.meta.overlap.p + t.meta.overlap.q) / 2.0
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    let inside = ratios.iter().filter(|r| (0.15..=0.4).contains(*r)).count();
    eprintln!("gap-100 overlaps {ratios:.2?}");
    assert!(inside * 10 >= ratios.len() * 7, "only {inside} of {} in 15-40%: {ratios:.2?}", ratios.len());
    assert!((0.2..0.35).contains(&ratios[ratios.len() / 2]), "median {ratios:.2?}");
}

#[test]
fn random_image_frames_carry_their_own_frustum_labels() {
    // `--image random-frame` (the paper's I6): every image comes from a seeded random frame of the
    // range other than P and Q, and the frustum labels are those of that frame, not of P + offset.
    let dir = tempfile::tempdir().unwrap();
    let seq_dir = dir.path().join("seq");
    small_synth(&seq_dir, 5);
    let make = |out: &std::path::Path, seed: &str| {
        make_triplets(&seq_dir, out, &["--stride", "5", "--frames", "0..40", "--image", "random-frame", "--seed", seed])
    };
    let m = make(&dir.path().join("a"), "3");
    assert_eq!(m.image_frame, "random");
    assert_eq!(m.triplets.len(), 5);
    assert_eq!(make(&dir.path().join("b"), "3").triplets, m.triplets, "the same seed, the same images");
    assert_ne!(make(&dir.path().join("c"), "4").triplets, m.triplets, "another seed, other images");
    let seq = Sequence::open(&seq_dir, &OpenOptions::default()).unwrap();
    let protocol = m.protocol.clone();
    let mut not_between = 0;
    for name in &m.triplets {
        let t = TripletFolder::read(&dir.path().join("a").join(name)).unwrap();
        let f = t.meta.frames;
        assert!(f.i <= 40 && f.i != f.p && f.i != f.q, "{name}");
        not_between += (f.i != f.p + 10) as usize;
        let built = build(&seq, &protocol, f).unwrap();
        assert_eq!(built.p_frustum, t.p_frustum, "{name}: P's frustum labels follow frame {}", f.i);
        assert_eq!(built.q_frustum, t.q_frustum, "{name}");
        check_labels(&seq, &built, protocol.overlap_radius, protocol.frustum_depth_tolerance);
    }
    assert!(not_between >= 3, "only {not_between} images away from P + gap/2");
}
