//! The paper's figures (Figs. 8 to 12, and speeds) of one run or of runs side by side, as SVG text and PNG bytes.
//!
//! The font is compiled in (Ubuntu Light, through plotters' ab_glyph feature), so rendering needs no
//! system fonts and gives the same bytes on every machine. Nothing here touches files: the programs
//! write what these functions return.

mod figures;

use std::sync::OnceLock;

use plotters::prelude::*;
use results::{LegCost, Metrics, Sample};
use scenario::Mission;

pub use figures::horizontal_distance;

/// What the figures need of one run: its metrics and its 10 Hz track.
#[derive(Debug, Clone, PartialEq)]
pub struct Run<'a> {
    /// How panels and legends name the run, e.g. "tau-G DRHO".
    label: &'static str,
    /// UAV ids, in the order of each sample's `uavs`.
    ids: Vec<u32>,
    samples: &'a [Sample],
    /// Eq. 19 per leg of the tracking tasks.
    legs: &'a [LegCost],
    /// The first of the two UAVs that came closest: "the most dangerous UAV" of Fig. 9.
    closest: Option<u32>,
    /// Eq. 19 over the whole run (over the tracking tasks it is the sum of `legs`).
    cost_total: f64,
}

impl<'a> Run<'a> {
    /// A run as its `metrics.json` and `track.csv` describe it.
    pub fn new(metrics: &'a Metrics, samples: &'a [Sample]) -> Run<'a> {
        Run {
            label: metrics.planner.label(),
            ids: metrics.ids(),
            samples,
            legs: &metrics.cost.tracking_legs,
            closest: metrics.min_separation_at.map(|p| p.uavs[0]),
            cost_total: metrics.cost.total,
        }
    }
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
    Empty { label: &'static str },
    #[error("no runs to plot")]
    NoRuns,
    #[error("the compiled-in font could not be loaded")]
    Font,
    #[error("drawing {figure}: {message}")]
    Draw { figure: &'static str, message: String },
    #[error("encoding {figure}.png: {message}")]
    Encode { figure: &'static str, message: String },
}

/// The figures of one run: tracks, separation, UAV 1, buildings, intruders (if any), speeds,
/// tracking cost per leg.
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
    let intruders = (!mission.intruders.is_empty()).then_some(Intruders);
    [Some(Tracks), Some(Separation), Some(Uav1), Some(Buildings), intruders, Some(Speeds)]
        .into_iter()
        .flatten()
        .map(|k| render(k, mission, runs))
        .collect()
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
        return Err(PlotError::Empty { label: r.label });
    }
    let name = kind.name();
    let (svg, png) = both(name, kind.size(runs.len()), &Paper { kind, mission, runs })?;
    Ok(Figure { name, caption: kind.caption(runs), svg, png })
}

/// What one figure draws, on whichever backend.
trait Drawing {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String>;
}

struct Paper<'a> {
    kind: figures::Kind,
    mission: &'a Mission,
    runs: &'a [&'a Run<'a>],
}

impl Drawing for Paper<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String> {
        figures::draw(self.kind, root, self.mission, self.runs)
    }
}

struct Scale<'a>(&'a [results::scale::ScalePoint]);

impl Drawing for Scale<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<(), String> {
        figures::scale(root, self.0)
    }
}

/// The same drawing as SVG text and as PNG bytes.
fn both(name: &'static str, (w, h): (u32, u32), drawing: &impl Drawing) -> Result<(String, Vec<u8>), PlotError> {
    let draw_err = |message: String| PlotError::Draw { figure: name, message };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area();
        drawing.draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        drawing.draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let png = encode_png(&rgb, w, h).map_err(|e| PlotError::Encode { figure: name, message: e.to_string() })?;
    Ok((svg, png))
}

/// The scale curves of `launcher scale` (`scale.png`, `scale.svg`).
pub fn scale(points: &[results::scale::ScalePoint]) -> Result<Figure, PlotError> {
    font()?;
    if points.is_empty() {
        return Err(PlotError::NoRuns);
    }
    let name = "scale";
    let (svg, png) = both(name, (1400, 1000), &Scale(points))?;
    let caption =
        "Real-time factor, local solve times, broadcasts per agent and peak memory against the number of UAVs"
            .to_string();
    Ok(Figure { name, caption, svg, png })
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
