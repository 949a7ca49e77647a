//! The named choices of a bake, shared by the command line (clap's `ValueEnum`) and the
//! manifest (serde, the same lowercase names), each with the solver's value it stands for.

use lightbake_solver::bake::{DenoiseMode, Mode, PngEncoding, Quality};
use lightbake_solver::integrator::Solver;
use lightbake_solver::lightmap::directional::Directional;
use lightbake_solver::trace::surface::NormalLobe;
use serde::Deserialize;

/// `--quality`: 16, 64, 256 or 1024 samples per texel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum QualityChoice {
    Draft,
    Medium,
    High,
    Reference,
}

impl From<QualityChoice> for Quality {
    fn from(q: QualityChoice) -> Quality {
        match q {
            QualityChoice::Draft => Quality::Draft,
            QualityChoice::Medium => Quality::Medium,
            QualityChoice::High => Quality::High,
            QualityChoice::Reference => Quality::Reference,
        }
    }
}

/// `--solver`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum SolverChoice {
    Path,
    Radiosity,
}

impl From<SolverChoice> for Solver {
    fn from(s: SolverChoice) -> Solver {
        match s {
            SolverChoice::Path => Solver::Path,
            SolverChoice::Radiosity => Solver::Radiosity,
        }
    }
}

/// `--mode`: light maps on `TEXCOORD_1`, vertex colours, or both.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum ModeChoice {
    Texture,
    Vertex,
    Both,
}

impl From<ModeChoice> for Mode {
    fn from(m: ModeChoice) -> Mode {
        match m {
            ModeChoice::Texture => Mode::Texture,
            ModeChoice::Vertex => Mode::Vertex,
            ModeChoice::Both => Mode::Both,
        }
    }
}

/// `--denoise`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum DenoiseChoice {
    Auto,
    On,
    Off,
    Oidn,
}

impl From<DenoiseChoice> for DenoiseMode {
    fn from(d: DenoiseChoice) -> DenoiseMode {
        match d {
            DenoiseChoice::Auto => DenoiseMode::Auto,
            DenoiseChoice::On => DenoiseMode::On,
            DenoiseChoice::Off => DenoiseMode::Off,
            DenoiseChoice::Oidn => DenoiseMode::Oidn,
        }
    }
}

/// `--seams`: stitch, or leave the seams as baked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum SeamsChoice {
    Stitch,
    Off,
}

/// `--normal-lobe`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum NormalLobeChoice {
    Fold,
    Clip,
}

impl From<NormalLobeChoice> for NormalLobe {
    fn from(n: NormalLobeChoice) -> NormalLobe {
        match n {
            NormalLobeChoice::Fold => NormalLobe::Fold,
            NormalLobeChoice::Clip => NormalLobe::Clip,
        }
    }
}

/// `--png-encoding`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum PngEncodingChoice {
    Srgb,
    Rgbm,
}

impl From<PngEncodingChoice> for PngEncoding {
    fn from(p: PngEncodingChoice) -> PngEncoding {
        match p {
            PngEncodingChoice::Srgb => PngEncoding::Srgb,
            PngEncodingChoice::Rgbm => PngEncoding::Rgbm,
        }
    }
}

/// `--directional`: `auto` leaves it to the effect plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum DirectionalChoice {
    Auto,
    None,
    Sh,
    Dominant,
}

impl DirectionalChoice {
    /// The solver's setting: `None` for `auto`.
    pub(crate) fn mode(self) -> Option<Directional> {
        match self {
            DirectionalChoice::Auto => None,
            DirectionalChoice::None => Some(Directional::None),
            DirectionalChoice::Sh => Some(Directional::Sh),
            DirectionalChoice::Dominant => Some(Directional::Dominant),
        }
    }
}
