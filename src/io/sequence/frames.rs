//! The per-frame layout: `frame-%06d.color.{jpg,png}`, `frame-%06d.depth.png`,
//! `frame-%06d.pose.txt` (camera-to-world), with `camera-intrinsics.txt` (a 3x3 K; 7-Scenes,
//! 3DMatch RGB-D, `imlove synth`) or BundleFusion's `info.txt`.

use std::collections::HashMap;
use std::path::Path;

use super::{FrameRef, Layout, OpenOptions, PoseSource, Sequence};
use crate::error::{Error, Result};
use crate::geometry::Intrinsics;

pub(super) fn open(root: &Path, layout: Layout, opts: &OpenOptions) -> Result<Sequence> {
    let entries = std::fs::read_dir(root).map_err(|e| Error::io(root, e))?;
    let mut frames = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(root, e))?;
        let name = entry.file_name();
        let name = name.to_string_lossy();
        let Some(num) = name.strip_prefix("frame-").and_then(|r| r.strip_suffix(".depth.png")) else { continue };
        let Ok(id) = num.parse::<usize>() else { continue };
        let stem = format!("frame-{num}");
        let jpg = root.join(format!("{stem}.color.jpg"));
        let color = if jpg.is_file() { jpg } else { root.join(format!("{stem}.color.png")) };
        frames.push(FrameRef { id, color, depth: entry.path(), pose: PoseSource::File(root.join(format!("{stem}.pose.txt"))) });
    }
    if frames.is_empty() {
        return Err(Error::sequence(root, "no frame-NNNNNN.depth.png files"));
    }
    frames.sort_by_key(|f| f.id);
    let first = &frames[0];
    let dims = |p: &Path| image::image_dimensions(p).map_err(|e| Error::image(p, format!("could not read size ({e})")));
    let (color_k, depth_k, scale) = match layout {
        Layout::Bundlefusion => read_info_txt(&root.join("info.txt"))?,
        _ => {
            let kpath = root.join("camera-intrinsics.txt");
            let k = read_k3(&kpath)?;
            let (dw, dh) = dims(&first.depth)?;
            let (cw, ch) = dims(&first.color)?;
            (Intrinsics { width: cw, height: ch, ..k }, Intrinsics { width: dw, height: dh, ..k }, 1000.0)
        }
    };
    let (color_k, depth_k) = match opts.intrinsics {
        Some(k) => (k, k),
        None => (color_k, depth_k),
    };
    Ok(Sequence {
        root: root.to_path_buf(),
        layout,
        color_intrinsics: color_k,
        depth_intrinsics: depth_k,
        depth_scale: opts.depth_scale.unwrap_or(scale),
        frames,
    })
}

/// Reads a 3x3 intrinsic matrix (9 numbers); width and height are filled in by the caller.
fn read_k3(path: &Path) -> Result<Intrinsics> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|t| t.parse::<f64>().map_err(|_| Error::sequence(path, format!("'{t}' is not a number"))))
        .collect::<Result<_>>()?;
    if v.len() != 9 {
        return Err(Error::sequence(path, format!("expected a 3x3 matrix (9 numbers), found {}", v.len())));
    }
    let k = Intrinsics { fx: v[0], fy: v[4], cx: v[2], cy: v[5], width: 1, height: 1 };
    k.validate().map_err(|d| Error::sequence(path, d))?;
    Ok(k)
}

/// Reads BundleFusion's `info.txt`: colour and depth intrinsics (4x4, row-major) and sizes,
/// and `m_depthShift` (raw units per metre).
fn read_info_txt(path: &Path) -> Result<(Intrinsics, Intrinsics, f32)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let kv: HashMap<&str, &str> = text.lines().filter_map(|l| l.split_once('=')).map(|(k, v)| (k.trim(), v.trim())).collect();
    let get = |key: &str| kv.get(key).copied().ok_or_else(|| Error::sequence(path, format!("missing '{key}'")));
    let num =
        |key: &str| -> Result<f64> { get(key)?.parse::<f64>().map_err(|_| Error::sequence(path, format!("'{key}' is not a number"))) };
    let k4 = |key: &str, w: &str, h: &str| -> Result<Intrinsics> {
        let v: Vec<f64> = get(key)?.split_whitespace().filter_map(|t| t.parse().ok()).collect();
        if v.len() != 16 {
            return Err(Error::sequence(path, format!("'{key}' must hold 16 numbers")));
        }
        let k = Intrinsics { fx: v[0], fy: v[5], cx: v[2], cy: v[6], width: num(w)? as u32, height: num(h)? as u32 };
        k.validate().map_err(|d| Error::sequence(path, format!("{key}: {d}")))?;
        Ok(k)
    };
    let color = k4("m_calibrationColorIntrinsic", "m_colorWidth", "m_colorHeight")?;
    let depth = k4("m_calibrationDepthIntrinsic", "m_depthWidth", "m_depthHeight")?;
    let shift = num("m_depthShift")? as f32;
    if shift.is_nan() || shift <= 0.0 {
        return Err(Error::sequence(path, "m_depthShift must be positive"));
    }
    Ok((color, depth, shift))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_bundlefusion_info() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("info.txt");
        std::fs::write(
            &p,
            "m_versionNumber = 4\nm_colorWidth = 1296\nm_colorHeight = 968\nm_depthWidth = 640\nm_depthHeight = 480\n\
             m_depthShift = 1000\nm_calibrationColorIntrinsic = 1170.19 0 647.75 0 0 1170.19 483.75 0 0 0 1 0 0 0 0 1 \n\
             m_calibrationDepthIntrinsic = 583 0 320 0 0 583 240 0 0 0 1 0 0 0 0 1 \n",
        )
        .unwrap();
        let (c, d, s) = read_info_txt(&p).unwrap();
        assert_eq!((c.fx, c.cy, c.width, c.height), (1170.19, 483.75, 1296, 968));
        assert_eq!((d.fx, d.cx, d.width), (583.0, 320.0, 640));
        assert_eq!(s, 1000.0);
        std::fs::write(&p, "m_colorWidth = 1\n").unwrap();
        assert!(read_info_txt(&p).unwrap_err().to_string().contains("m_calibrationColorIntrinsic"));
    }
}
