//! The point encoder's colour input for models with point colours (the manifest's
//! `points.point_colors`), by the rule of the Python package's `imlove.indices.color_features`:
//! per point (r, g, b) / 255 − 0.5 and a has-colour flag of 1, or all four zero for a cloud
//! without colours (one model serves clouds with and without them).

/// A cloud's 8-bit colours, one per point, or `None` for a cloud without colours.
pub type PointColors<'a> = Option<&'a [[u8; 3]]>;

/// The `[n, 4]` colour features of a cloud of `n` points with `colors`; for a cloud without
/// colours, all zeros.
pub fn color_features(colors: PointColors, n: usize) -> Vec<[f32; 4]> {
    match colors {
        // In f32 as numpy evaluates `rgb.astype(float32) / 255.0 - 0.5`: the same bits.
        Some(c) => c.iter().map(|rgb| [channel(rgb[0]), channel(rgb[1]), channel(rgb[2]), 1.0]).collect(),
        None => vec![[0.0; 4]; n],
    }
}

fn channel(v: u8) -> f32 {
    v as f32 / 255.0 - 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_are_centred_and_flagged_and_a_cloud_without_them_is_all_zero() {
        let f = color_features(Some(&[[0, 255, 51], [128, 1, 204]]), 2);
        assert_eq!(f[0], [-0.5, 0.5, 51.0 / 255.0 - 0.5, 1.0]);
        assert_eq!(f[1][3], 1.0);
        assert_eq!(f[1][0].to_bits(), (128f32 / 255f32 - 0.5f32).to_bits());
        assert_eq!(color_features(None, 3), vec![[0.0; 4]; 3]);
    }
}
