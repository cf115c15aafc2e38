//! The paper's figures (Figs. 8 to 12, and speeds) of one run or of runs side by side, as SVG text and PNG bytes.
//!
//! The font is compiled in (Ubuntu Light, through plotters' ab_glyph feature), so rendering needs no
//! system fonts and gives the same bytes on every machine. Nothing here touches files: the programs
//! write what these functions return.

mod figures;

use std::sync::OnceLock;

use plotters::prelude::*;
use scenario::Mission;
use world::{LegCost, Sample};

pub use figures::horizontal_distance;

/// What the figures need of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// How panels and legends name the run, e.g. "tau-G DRHO".
    pub label: String,
    /// UAV ids, in the order of each sample's `uavs`.
    pub ids: Vec<u32>,
    /// The 10 Hz track.
    pub samples: Vec<Sample>,
    /// Eq. 19 per leg of the tracking tasks.
    pub legs: Vec<LegCost>,
    /// The two UAVs that came closest: the first is "the most dangerous UAV" of Fig. 9.
    pub closest_pair: (u32, u32),
    /// Eq. 19 over the whole run (over the tracking tasks it is the sum of `legs`).
    pub cost_total: f64,
}

/// One rendered figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem: `<name>.svg` and `<name>.png`.
    pub name: &'static str,
    /// What it shows, for reports.
    pub caption: String,
    pub svg: String,
    pub png: Vec<u8>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    #[error("run `{label}` has no samples to plot")]
    Empty { label: String },
    #[error("no runs to plot")]
    NoRuns,
    #[error("the compiled-in font could not be loaded")]
    Font,
    #[error("drawing {figure}: {message}")]
    Draw { figure: &'static str, message: String },
    #[error("encoding {figure}.png: {message}")]
    Encode { figure: &'static str, message: String },
}

/// The figures of one run: tracks, separation, UAV 1, buildings, speeds, tracking cost per leg.
pub fn single(mission: &Mission, run: &Run) -> Result<Vec<Figure>, PlotError> {
    let mut out = side_by_side(mission, &[run])?;
    out.push(render(figures::Kind::LegCosts, mission, &[run])?);
    Ok(out)
}

/// The same figures with one panel per run and shared axes, plus, for two runs, the cost ratio of
/// the first to the second per tracking leg (Fig. 12).
pub fn compare(mission: &Mission, a: &Run, b: &Run) -> Result<Vec<Figure>, PlotError> {
    let mut out = side_by_side(mission, &[a, b])?;
    out.push(render(figures::Kind::CostRatio, mission, &[a, b])?);
    Ok(out)
}

fn side_by_side(mission: &Mission, runs: &[&Run]) -> Result<Vec<Figure>, PlotError> {
    use figures::Kind::*;
    [Tracks, Separation, Uav1, Buildings, Speeds].into_iter().map(|k| render(k, mission, runs)).collect()
}

fn font() -> Result<(), PlotError> {
    static LOADED: OnceLock<bool> = OnceLock::new();
    let ok = *LOADED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

fn render(kind: figures::Kind, mission: &Mission, runs: &[&Run]) -> Result<Figure, PlotError> {
    font()?;
    if runs.is_empty() {
        return Err(PlotError::NoRuns);
    }
    if let Some(r) = runs.iter().find(|r| r.samples.is_empty() || r.ids.is_empty()) {
        return Err(PlotError::Empty { label: r.label.clone() });
    }
    let name = kind.name();
    let (w, h) = kind.size(runs.len());
    let draw_err = |message: String| PlotError::Draw { figure: name, message };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        figures::draw(kind, &root, mission, runs).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        figures::draw(kind, &root, mission, runs).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let png = encode_png(&rgb, w, h).map_err(|e| PlotError::Encode { figure: name, message: e.to_string() })?;
    Ok(Figure { name, caption: kind.caption(runs), svg, png })
}

fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}
