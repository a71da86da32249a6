//! PLY point clouds through `ply-rs-bw`: reads ascii and binary (little/big endian) files with
//! float or double coordinates, optional colours, extra properties and extra elements; writes
//! binary little endian (or ascii) `x y z [red green blue]`.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;
use std::sync::Arc;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, Property, PropertyAccess, PropertyAccessResult, PropertyDef, PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use crate::error::{Error, Result};
use crate::geometry::PointCloud;

/// One vertex as read: coordinates (any numeric type, widened) and an optional colour.
#[derive(Default)]
struct VertexIn {
    xyz: [f64; 3],
    rgb: [u8; 3],
}

fn scalar_f64(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        _ => return None,
    })
}

impl PropertyAccess for VertexIn {
    fn new() -> Self {
        VertexIn::default()
    }
    fn set_property(&mut self, name: &str, p: Property) -> PropertyAccessResult {
        let axis = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            "red" | "r" | "diffuse_red" => 3,
            "green" | "g" | "diffuse_green" => 4,
            "blue" | "b" | "diffuse_blue" => 5,
            _ => return PropertyAccessResult::Ignored,
        };
        let Some(v) = scalar_f64(&p) else { return PropertyAccessResult::Ignored };
        if axis < 3 {
            self.xyz[axis] = v;
        } else {
            // Float colours are taken as 0..1, integer ones as 0..255.
            self.rgb[axis - 3] = match p {
                Property::Float(_) | Property::Double(_) => colour_from_unit(v),
                _ => v.clamp(0.0, 255.0) as u8,
            };
        }
        PropertyAccessResult::Set
    }
    fn set_float(&mut self, name: &str, v: f32) -> PropertyAccessResult {
        match name {
            "x" => self.xyz[0] = v as f64,
            "y" => self.xyz[1] = v as f64,
            "z" => self.xyz[2] = v as f64,
            _ => return self.set_property(name, Property::Float(v)),
        }
        PropertyAccessResult::Set
    }
    fn set_uchar(&mut self, name: &str, v: u8) -> PropertyAccessResult {
        match name {
            "red" | "r" | "diffuse_red" => self.rgb[0] = v,
            "green" | "g" | "diffuse_green" => self.rgb[1] = v,
            "blue" | "b" | "diffuse_blue" => self.rgb[2] = v,
            _ => return self.set_property(name, Property::UChar(v)),
        }
        PropertyAccessResult::Set
    }
}

/// An element whose values are all dropped (faces and other elements before the vertices).
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

/// A colour channel given in 0..1 (PLY float colours, Open3D's) as 0..255, rounded and clamped.
pub fn colour_from_unit(v: f64) -> u8 {
    (v * 255.0).round().clamp(0.0, 255.0) as u8
}

/// Reads the `vertex` element of a PLY file. Points are returned as they are (NaN included:
/// see [`PointCloud::retain_finite`]); colours are kept when the file has red, green and blue.
pub fn read_ply(path: &Path) -> Result<PointCloud> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    read_ply_from(BufReader::with_capacity(1 << 20, file), path)
}

/// [`read_ply`] from any buffered reader; `path` only names the source in errors.
pub fn read_ply_from<R: std::io::BufRead>(source: R, path: &Path) -> Result<PointCloud> {
    let mut reader = Reader::new(source);
    let header =
        Parser::<Skip>::new().read_header(&mut reader).map_err(|e| Error::cloud(path, format!("not a readable PLY header ({e})")))?;
    let Some(vertex_def) = header.elements.get("vertex") else {
        return Err(Error::cloud(path, "the PLY file has no 'vertex' element"));
    };
    for axis in ["x", "y", "z"] {
        match vertex_def.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => return Err(Error::cloud(path, format!("vertex property '{axis}' is a list"))),
            None => return Err(Error::cloud(path, format!("vertex element has no '{axis}' property"))),
        }
    }
    let has_color = ["red", "green", "blue"].iter().all(|c| vertex_def.properties.contains_key(*c))
        || ["r", "g", "b"].iter().all(|c| vertex_def.properties.contains_key(*c))
        || ["diffuse_red", "diffuse_green", "diffuse_blue"].iter().all(|c| vertex_def.properties.contains_key(*c));
    let skip = Parser::<Skip>::new();
    let vparser = Parser::<VertexIn>::new();
    for (name, def) in &header.elements {
        if name == "vertex" {
            let verts = vparser
                .read_payload_for_element(&mut reader, def, &header)
                .map_err(|e| Error::cloud(path, format!("vertex data is malformed or truncated ({e})")))?;
            let points: Vec<[f32; 3]> = verts.iter().map(|v| [v.xyz[0] as f32, v.xyz[1] as f32, v.xyz[2] as f32]).collect();
            let colors = has_color.then(|| verts.iter().map(|v| v.rgb).collect());
            return Ok(PointCloud { points, colors });
        }
        // Elements before the vertices have to be read through to reach them.
        skip.read_payload_for_element(&mut reader, def, &header)
            .map_err(|e| Error::cloud(path, format!("element '{name}' is malformed or truncated ({e})")))?;
    }
    unreachable!("the vertex element was found in the header")
}

/// One vertex as written: position, colour and any extra float properties by name.
struct VertexOut {
    xyz: [f32; 3],
    rgb: [u8; 3],
    extra_names: Arc<Vec<String>>,
    extra: Vec<f32>,
}

impl PropertyAccess for VertexOut {
    fn new() -> Self {
        VertexOut { xyz: [0.0; 3], rgb: [0; 3], extra_names: Arc::default(), extra: Vec::new() }
    }
    fn get_float(&self, name: &str) -> Option<f32> {
        match name {
            "x" => Some(self.xyz[0]),
            "y" => Some(self.xyz[1]),
            "z" => Some(self.xyz[2]),
            _ => self.extra_names.iter().position(|n| n == name).map(|i| self.extra[i]),
        }
    }
    fn get_uchar(&self, name: &str) -> Option<u8> {
        match name {
            "red" => Some(self.rgb[0]),
            "green" => Some(self.rgb[1]),
            "blue" => Some(self.rgb[2]),
            _ => None,
        }
    }
}

/// Encodes a cloud as PLY bytes: `float x y z`, `uchar red green blue` when coloured, and one
/// `float` property per entry of `scalars` (each with one value per point).
pub fn encode_ply(cloud: &PointCloud, scalars: &[(&str, &[f32])], encoding: Encoding) -> Result<Vec<u8>> {
    if let Some((name, _)) = scalars.iter().find(|(_, v)| v.len() != cloud.len()) {
        return Err(Error::Invalid(format!("PLY property '{name}' has the wrong length")));
    }
    let mut ply = Ply::<VertexOut>::new();
    ply.header.encoding = encoding;
    ply.header.comments.push("written by imlove".into());
    let mut def = ElementDef::new("vertex".into());
    for axis in ["x", "y", "z"] {
        def.properties.add(PropertyDef::new(axis.into(), PropertyType::Scalar(ScalarType::Float)));
    }
    if cloud.colors.is_some() {
        for c in ["red", "green", "blue"] {
            def.properties.add(PropertyDef::new(c.into(), PropertyType::Scalar(ScalarType::UChar)));
        }
    }
    for (name, _) in scalars {
        def.properties.add(PropertyDef::new(name.to_string(), PropertyType::Scalar(ScalarType::Float)));
    }
    ply.header.elements.add(def);
    let names = Arc::new(scalars.iter().map(|(n, _)| n.to_string()).collect::<Vec<_>>());
    let verts = (0..cloud.len())
        .map(|i| VertexOut {
            xyz: cloud.points[i],
            rgb: cloud.colors.as_ref().map_or([0; 3], |c| c[i]),
            extra_names: names.clone(),
            extra: scalars.iter().map(|(_, v)| v[i]).collect(),
        })
        .collect();
    ply.payload.insert("vertex".into(), verts);
    let mut out = Vec::with_capacity(256 + cloud.len() * (15 + 4 * scalars.len()));
    Writer::new().write_ply(&mut out, &mut ply).map_err(|e| Error::Invalid(format!("could not encode PLY: {e}")))?;
    Ok(out)
}

/// Writes a cloud to `path` as binary little endian PLY (atomically).
pub fn write_ply(path: &Path, cloud: &PointCloud) -> Result<()> {
    super::write_atomic(path, &encode_ply(cloud, &[], Encoding::BinaryLittleEndian)?)
}

/// Writes a cloud with per-point float properties (e.g. overlap probability) for viewers.
pub fn write_ply_with_scalars(path: &Path, cloud: &PointCloud, scalars: &[(&str, &[f32])]) -> Result<()> {
    super::write_atomic(path, &encode_ply(cloud, scalars, Encoding::BinaryLittleEndian)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binary_round_trip_keeps_points_and_colours() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.ply");
        let cloud = PointCloud::with_colors(vec![[1.0, -2.5, 3.25], [0.0, 1e-3, 7.0]], vec![[1, 2, 3], [255, 0, 128]]);
        write_ply(&path, &cloud).unwrap();
        assert_eq!(read_ply(&path).unwrap(), cloud);
    }
}
