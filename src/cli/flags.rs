//! Flags shared by several subcommands, and the CLI's own value enums: clap stays in `cli`, and
//! each flag group converts into the plain type the library takes.

use std::path::PathBuf;

use anyhow::Context;

use imlove::eval::datasets::{DatasetKind, ImageSource, Split};
use imlove::geometry::units::Unit;
use imlove::geometry::Intrinsics;
use imlove::io::sequence::{parse_intrinsics, Layout};
use imlove::model::{default_model_dir, Graphs};
use imlove::pipeline::estimate::{Estimator, Features, PipelineOptions, Refine, Selection, SensorChoice};
use imlove::pipeline::units::UnitChoice;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RefineArg {
    None,
    Icp,
}

/// How the final transform is estimated from the network's correspondences.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EstimatorArg {
    /// The paper's: weighted SVD over the soft correspondences (the manifest's iterations: one
    /// for the shipped models, whose point features do not change as the source moves).
    Soft,
    /// Also RANSAC + reweighted Kabsch over the final correspondences; keeps the candidate that
    /// explains more correspondence weight.
    Robust,
}

/// Which matches the robust estimator uses (`--features`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeaturesArg {
    /// The network's learned descriptors.
    Learned,
    /// FPFH on 5 cm voxels, guided by the network's predicted overlap (--overlap-guide).
    Fpfh,
    /// Both; each gives a RANSAC candidate, all scored on the union of the matches.
    Both,
}

/// `--selection`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SelectionArg {
    Pooled,
    PerSet,
    Balanced,
    Overlap,
    Verified,
}

/// How a pair is registered (shared by `register` and `eval`).
#[derive(clap::Args, Debug, Clone)]
pub struct PipelineArgs {
    /// Voxel size (metres) the clouds are averaged on before sampling (the training's 0.025).
    #[arg(long, default_value_t = 0.025)]
    pub voxel: f32,
    #[arg(long, value_enum, default_value_t = EstimatorArg::Robust)]
    pub estimator: EstimatorArg,
    /// Refine the network's estimate on the clouds.
    #[arg(long, value_enum, default_value_t = RefineArg::None)]
    pub refine: RefineArg,
    /// Voxel size (metres) of the clouds ICP runs on (0 = every point).
    #[arg(long, default_value_t = 0.01)]
    pub icp_voxel: f32,
    /// RANSAC hypotheses over the descriptor matches (robust estimator).
    #[arg(long, default_value_t = 50_000)]
    pub ransac_iterations: usize,
    /// RANSAC over the matches stops early once an all-inlier sample has been drawn with this
    /// probability, given the best inlier fraction so far (Open3D's rule and its 3DMatch value;
    /// 1 = never early). 0.999 registers the same 39 low-overlap validation pairs as 1 with the
    /// robust stage in about half the time.
    #[arg(long, default_value_t = 0.999, value_parser = parse_fraction)]
    pub ransac_confidence: f64,
    /// The robust estimator considers only rotations up to this many degrees between P and Q
    /// (180 = any rotation; a limit the user gives is reported in the output).
    #[arg(long, default_value_t = 180.0)]
    pub max_rotation: f64,
    /// A rotation prior (degrees): beside each RANSAC's best candidate, its best one turning by
    /// at most this much is a candidate too (scans along one walk-through rarely turn further;
    /// 180 = none). A prior, not a limit: the verifier chooses among all candidates.
    #[arg(long, default_value_t = 90.0)]
    pub rotation_prior: f64,
    /// Samples of each cloud the descriptors are matched on (robust estimator): the network's
    /// sample plus this many minus one further farthest-point samples from other start points
    /// (a cloud with no more points than the model's N is used whole each time).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=8))]
    pub match_samples: u32,
    /// Matches the robust estimator's RANSAC runs on and scores candidates by (both: chosen on
    /// the low-overlap validation split, 87.2% against 71.8% for learned and 69.2% for FPFH).
    #[arg(long, value_enum, default_value_t = FeaturesArg::Both)]
    pub features: FeaturesArg,
    /// How the robust estimator's candidates are compared: by the verifier's probability that
    /// each is right, from evidence apart from the matches that proposed it (verified; a second
    /// model on the kept one gives the confidence, both fitted on every validation domain), by
    /// the fraction of the pooled matches they explain (pooled), by the highest fraction of one
    /// match set (per-set), by the mean of the sets' fractions (balanced) or by the overlap they
    /// make of the clouds (overlap).
    #[arg(long, value_enum, default_value_t = SelectionArg::Verified)]
    pub selection: SelectionArg,
    /// With FPFH matches: the fraction of each cloud's 5 cm voxel points kept for matching, those
    /// the network predicts most likely in the overlap (1 = all points; the network then plays no
    /// part in the FPFH matches).
    #[arg(long, default_value_t = 1.0, value_parser = parse_fraction)]
    pub overlap_guide: f64,
    /// Where the photo looks, as more candidates: FPFH matching and RANSAC again among each
    /// cloud's points whose stage-1 probability of lying in the image's frustum is at least this
    /// (0 = none; the uncut clouds' candidates stay, and the verifier chooses among all).
    #[arg(long, default_value_t = 0.0, value_parser = parse_probability)]
    pub frustum_cut: f64,
    /// Where the photo was taken, as a candidate: the photo's pose in each cloud (its keypoints
    /// matched with the cloud's colours seen from its sensor), composed into T. Needs clouds with
    /// colours, each a single view in its sensor's frame; otherwise the output says why not.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set, value_name = "BOOL")]
    pub photo_pose: bool,
    /// With the verified selection, the photo pose is computed only when the estimate without it
    /// has a confidence under this (1 = always, beside the network; faster where the geometry is
    /// sure).
    #[arg(long, default_value_t = imlove::pipeline::estimate::PHOTO_GATE, value_parser = parse_probability, value_name = "C")]
    pub photo_gate: f64,
    /// Where each cloud's sensor is: `auto` finds it where the cloud is not seen from the origin
    /// looking along +z (moved, fused or exported clouds), registers in the found frames and as
    /// given, and keeps the more confident estimate; `found` registers in the found frames alone;
    /// `origin` takes the origin. The output says where a sensor was found.
    #[arg(long, value_enum, default_value_t = SensorArg::Auto)]
    pub sensor: SensorArg,
    /// Where a sensor was found and the estimate in its frame has a confidence under this, the
    /// pair is also registered with that sensor turned by a half turn about its view axis (the
    /// turn a view's outline does not tell), and the more confident estimate kept (0 = never,
    /// 1 = always).
    #[arg(long, default_value_t = imlove::pipeline::estimate::HALF_TURN_GATE, value_parser = parse_probability, value_name = "C")]
    pub half_turn_gate: f64,
    /// Which draw of the clouds' voxel grids, samples and RANSAC's hypotheses to register with
    /// (0 = the default; another number gives another draw, as good a registration: where results
    /// differ across draws, the pair is one the pipeline finds only sometimes).
    #[arg(long, default_value_t = 0, value_name = "K")]
    pub draw: u64,
    /// Where the estimate's confidence is under this, the pair is registered again with the
    /// next draw and the more confident estimate kept (0 = never, 1 = always).
    #[arg(long, default_value_t = imlove::pipeline::estimate::REDRAW_GATE, value_parser = parse_probability, value_name = "C")]
    pub redraw_gate: f64,
    /// The network's own sample is matched and verified first; where its estimate's confidence
    /// is at least this, it is kept and the further samples and the photo pose skipped (1 =
    /// never, as with `--photo-gate 1`)
    #[arg(long, default_value_t = imlove::pipeline::estimate::FIRST_PASS_GATE, value_parser = parse_probability, value_name = "C")]
    pub first_pass_gate: f64,
    /// The clouds' length unit: detected from each cloud's extent and point spacing (`auto`), or
    /// given. The pipeline works in metres; T is given in the clouds' own unit.
    #[arg(long, value_enum, default_value_t = UnitsArg::Auto)]
    pub units: UnitsArg,
}

/// `--sensor`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorArg {
    Auto,
    Found,
    Origin,
}

/// `--units`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnitsArg {
    Auto,
    M,
    Cm,
    Mm,
}

impl From<UnitsArg> for UnitChoice {
    fn from(a: UnitsArg) -> UnitChoice {
        match a {
            UnitsArg::Auto => UnitChoice::Auto,
            UnitsArg::M => UnitChoice::Given(Unit::M),
            UnitsArg::Cm => UnitChoice::Given(Unit::Cm),
            UnitsArg::Mm => UnitChoice::Given(Unit::Mm),
        }
    }
}

/// A number in [0, 1].
fn parse_probability(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().ok().filter(|x| (0.0..=1.0).contains(x)).ok_or(format!("'{s}' is not a probability in [0, 1]"))
}

/// A number in (0, 1].
fn parse_fraction(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().ok().filter(|x| *x > 0.0 && *x <= 1.0).ok_or(format!("'{s}' is not a fraction in (0, 1]"))
}

impl From<&PipelineArgs> for PipelineOptions {
    fn from(a: &PipelineArgs) -> PipelineOptions {
        PipelineOptions {
            voxel: a.voxel,
            estimator: match a.estimator {
                EstimatorArg::Soft => Estimator::Soft,
                EstimatorArg::Robust => Estimator::Robust,
            },
            refine: match a.refine {
                RefineArg::None => Refine::None,
                RefineArg::Icp => Refine::Icp,
            },
            icp_voxel: a.icp_voxel,
            ransac_iterations: a.ransac_iterations,
            ransac_confidence: a.ransac_confidence,
            max_rotation: a.max_rotation,
            rotation_prior: a.rotation_prior,
            match_samples: a.match_samples as usize,
            features: match a.features {
                FeaturesArg::Learned => Features::Learned,
                FeaturesArg::Fpfh => Features::Fpfh,
                FeaturesArg::Both => Features::Both,
            },
            selection: match a.selection {
                SelectionArg::Pooled => Selection::Pooled,
                SelectionArg::PerSet => Selection::PerSet,
                SelectionArg::Balanced => Selection::Balanced,
                SelectionArg::Overlap => Selection::Overlap,
                SelectionArg::Verified => Selection::Verified,
            },
            overlap_guide: a.overlap_guide,
            frustum_cut: a.frustum_cut,
            photo_pose: a.photo_pose,
            photo_gate: a.photo_gate,
            half_turn_gate: a.half_turn_gate,
            draw: a.draw,
            redraw_gate: a.redraw_gate,
            first_pass_gate: a.first_pass_gate,
            photo_on_one_thread: false,
            sensor: match a.sensor {
                SensorArg::Auto => SensorChoice::Auto,
                SensorArg::Found => SensorChoice::Found,
                SensorArg::Origin => SensorChoice::Origin,
            },
        }
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct ModelArgs {
    /// Model folder (default: $IMLOVE_MODEL, else the shipped default model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// ONNX Runtime intra-op threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
}

impl ModelArgs {
    pub fn dir(&self) -> PathBuf {
        self.model.clone().unwrap_or_else(default_model_dir)
    }

    pub fn load(&self) -> anyhow::Result<Graphs> {
        Ok(Graphs::load(&self.dir(), self.threads)?)
    }
}

/// `eval --dataset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DatasetArg {
    /// DIR/<pair>/{P.ply, Q.ply, I.png, gt.txt}
    Pairs,
    /// make-triplets output (manifest.json + folders)
    Triplets,
    /// a 7-Scenes / 3DMatch RGB-D sequence folder
    #[value(name = "7scenes")]
    SevenScenes,
    /// a TUM RGB-D sequence folder (needs --intrinsics)
    Tum,
    /// BundleFusion: a folder of sequences (sorted: 0-3 train, 4 val, 5-6 test) or one sequence
    Bundlefusion,
    /// a Redwood / Open3D sequence folder (image/, depth/, trajectory.log)
    Redwood,
}

impl From<DatasetArg> for DatasetKind {
    fn from(a: DatasetArg) -> DatasetKind {
        match a {
            DatasetArg::Pairs => DatasetKind::Pairs,
            DatasetArg::Triplets => DatasetKind::Triplets,
            DatasetArg::SevenScenes => DatasetKind::SevenScenes,
            DatasetArg::Tum => DatasetKind::Tum,
            DatasetArg::Bundlefusion => DatasetKind::Bundlefusion,
            DatasetArg::Redwood => DatasetKind::Redwood,
        }
    }
}

/// `eval --split`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SplitArg {
    Train,
    Val,
    Test,
}

impl From<SplitArg> for Split {
    fn from(a: SplitArg) -> Split {
        match a {
            SplitArg::Train => Split::Train,
            SplitArg::Val => Split::Val,
            SplitArg::Test => Split::Test,
        }
    }
}

/// `make-triplets --layout`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutArg {
    /// `frame-%06d.*` with `camera-intrinsics.txt` (7-Scenes, 3DMatch RGB-D).
    #[value(name = "7scenes")]
    SevenScenes,
    /// `frame-%06d.*` with BundleFusion's `info.txt`.
    Bundlefusion,
    /// TUM RGB-D: `rgb.txt`, `depth.txt` (or `associate.txt` / `rgbd_assoc.txt`), `groundtruth.txt`.
    Tum,
    /// Made by `imlove synth` (the per-frame layout with exact poses).
    Synthetic,
    /// Redwood / Open3D: `image/`, `depth/`, `trajectory.log`.
    Redwood,
}

impl From<LayoutArg> for Layout {
    fn from(a: LayoutArg) -> Layout {
        match a {
            LayoutArg::SevenScenes => Layout::SevenScenes,
            LayoutArg::Bundlefusion => Layout::Bundlefusion,
            LayoutArg::Tum => Layout::Tum,
            LayoutArg::Synthetic => Layout::Synthetic,
            LayoutArg::Redwood => Layout::Redwood,
        }
    }
}

/// `MIN..MAX` overlap ratios, both in [0, 1].
pub fn parse_overlap_range(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once("..").ok_or("expected MIN..MAX, e.g. 0.15..0.40")?;
    let num = |t: &str| t.trim().parse::<f64>().ok().filter(|x| (0.0..=1.0).contains(x)).ok_or(format!("'{t}' is not a ratio in [0, 1]"));
    let (a, b) = (num(a)?, num(b)?);
    if b < a {
        return Err(format!("empty overlap range {a}..{b}"));
    }
    Ok((a, b))
}

/// Which image each pair is registered with (`eval --image`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageArg {
    /// The pair's own image.
    Own,
    /// The image of the pair half the dataset away (the ablation's wrong image).
    OtherPair,
    /// A random frame of the whole source sequence (the paper's I6), fixed per pair.
    RandomFrame,
}

impl From<ImageArg> for ImageSource {
    fn from(a: ImageArg) -> ImageSource {
        match a {
            ImageArg::Own => ImageSource::Own,
            ImageArg::OtherPair => ImageSource::OtherPair,
            ImageArg::RandomFrame => ImageSource::RandomFrame,
        }
    }
}

/// Which image each triplet gets (`make-triplets --image`): the values of [`ImageArg`] that a
/// triplet can carry.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TripletImageArg {
    /// The frame between P and Q (at --image-offset).
    Own,
    /// A random frame of the --frames range (the paper's I6), seeded by --seed.
    RandomFrame,
}

/// A `--frames FIRST..LAST` value.
pub fn parse_range(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s.split_once("..").ok_or("expected FIRST..LAST, e.g. 250..749")?;
    let a: usize = a.trim().parse().map_err(|_| format!("'{a}' is not a frame number"))?;
    let b: usize = b.trim().parse().map_err(|_| format!("'{b}' is not a frame number"))?;
    if b < a {
        return Err(format!("empty range {a}..{b}"));
    }
    Ok((a, b))
}

/// The `--intrinsics` value: a preset, inline numbers, or a file with the numbers.
pub fn resolve_intrinsics(s: &str) -> anyhow::Result<Intrinsics> {
    // The TUM presets, from the TUM RGB-D benchmark's calibration page (ROS default camera).
    let preset = match s {
        "tum-fr1" => Some("517.3,516.5,318.6,255.3,640,480"),
        "tum-fr2" => Some("520.9,521.0,325.1,249.7,640,480"),
        "tum-fr3" => Some("535.4,539.2,320.1,247.6,640,480"),
        _ => None,
    };
    if let Some(p) = preset {
        return Ok(parse_intrinsics(p).expect("valid preset"));
    }
    if std::path::Path::new(s).is_file() {
        let text = std::fs::read_to_string(s).with_context(|| format!("reading intrinsics file {s}"))?;
        let joined = text.split(|c: char| c == ',' || c.is_whitespace()).filter(|t| !t.is_empty()).collect::<Vec<_>>().join(",");
        return parse_intrinsics(&joined).map_err(|e| anyhow::anyhow!("{s}: {e}"));
    }
    parse_intrinsics(s).map_err(|e| anyhow::anyhow!("--intrinsics: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Probe {
        #[command(flatten)]
        pipeline: PipelineArgs,
    }

    #[test]
    fn the_flags_default_to_the_librarys_options() {
        // The Python package takes the library's defaults; the CLI must give the same ones.
        let flags = Probe::try_parse_from(["probe"]).expect("no flags parse");
        let from_flags = PipelineOptions::from(&flags.pipeline);
        assert_eq!(format!("{from_flags:?}"), format!("{:?}", PipelineOptions::default()));
        let changed = Probe::try_parse_from(["probe", "--voxel", "0.05"]).expect("parses");
        assert_ne!(format!("{:?}", PipelineOptions::from(&changed.pipeline)), format!("{:?}", PipelineOptions::default()));
    }
}
