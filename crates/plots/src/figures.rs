//! Each figure drawn on any plotters backend, so the SVG and the PNG come from the same code.

use glam::DVec3;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use scenario::{BuildingSpec, Mission, Task};

use crate::Run;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Tracks,
    Separation,
    Uav1,
    Buildings,
    /// Only for missions with intruders.
    Intruders,
    Speeds,
    LegCosts,
    CostRatio,
}

impl Kind {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Kind::Tracks => "tracks",
            Kind::Separation => "separation",
            Kind::Uav1 => "uav1",
            Kind::Buildings => "buildings",
            Kind::Intruders => "intruders",
            Kind::Speeds => "speeds",
            Kind::LegCosts => "tracking_cost",
            Kind::CostRatio => "cost_ratio",
        }
    }

    /// Pixels of the whole figure with `n` panels side by side.
    pub(crate) fn size(self, n: usize) -> (u32, u32) {
        let n = n.max(1) as u32;
        match self {
            Kind::Tracks => (860 * n, 900),
            Kind::Uav1 => (1100 * n, 680),
            Kind::Separation | Kind::Buildings | Kind::Intruders | Kind::Speeds => (1000 * n, 560),
            Kind::LegCosts | Kind::CostRatio => (1100, 600),
        }
    }

    pub(crate) fn caption(self, runs: &[&Run]) -> String {
        let first = runs.first().and_then(|r| r.ids.first()).copied().unwrap_or(1);
        match self {
            Kind::Tracks => {
                "Tracks seen from above (x north, y east) with the buildings' footprints, the middle point \
                             and the formation at key times (paper Fig. 8); intruders dashed, a cross where they end"
                    .to_string()
            }
            Kind::Separation => {
                "Distance from the most dangerous UAV (in the closest pair) to each other UAV, with the \
                                 collision radius and R_safe (Fig. 9)"
                    .to_string()
            }
            Kind::Uav1 => format!("UAV {first}'s position and velocity against its reference (Fig. 10)"),
            Kind::Buildings => {
                "Horizontal distance from each UAV to the nearest building at its altitude (Fig. 11)".to_string()
            }
            Kind::Intruders => {
                "Distance from each UAV to the nearest intruder's surface (bodies that do not talk, seen only \
                 within R_view), with the collision radius and R_safe"
                    .to_string()
            }
            Kind::Speeds => "Speed of each UAV, with v_max".to_string(),
            Kind::LegCosts => {
                "Eq. 19 cost of each leg of the tracking tasks, summed over the UAVs (Fig. 12's terms)".to_string()
            }
            Kind::CostRatio => format!(
                "Eq. 19 cost ratio {} / {} per tracking leg, over all tracking and over the whole mission (Fig. 12); \
                 below 1 the first is cheaper",
                runs.first().map_or("?", |r| r.label),
                runs.get(1).map_or("?", |r| r.label)
            ),
        }
    }
}

/// plotters' errors are generic over the backend; a figure only needs their text.
trait ErrText<T> {
    fn err_text(self) -> Result<T, String>;
}

impl<T, E: std::fmt::Display> ErrText<T> for Result<T, E> {
    fn err_text(self) -> Result<T, String> {
        self.map_err(|e| e.to_string())
    }
}

type Area<DB> = DrawingArea<DB, Shift>;

const FONT: &str = "sans-serif";

/// Tableau 10: distinguishable, and readable by most colour-blind readers.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

const GRID: RGBColor = RGBColor(238, 238, 238);
/// A building's footprint on the ground, and its cross-section at the flight altitude.
const FOOTPRINT: RGBColor = RGBColor(228, 228, 228);
const SECTION: RGBColor = RGBColor(190, 190, 190);
const INTRUDER: RGBColor = RGBColor(60, 60, 60);

/// The median altitude flown (m, up), where the map's cross-sections are cut.
fn flight_altitude(runs: &[&Run]) -> f64 {
    let mut alts: Vec<f64> =
        runs.iter().flat_map(|r| r.samples.iter().flat_map(|s| s.uavs.iter().map(|u| -u.p[2]))).collect();
    alts.sort_by(f64::total_cmp);
    alts.get(alts.len() / 2).copied().unwrap_or(0.0)
}

pub(crate) fn draw<DB: DrawingBackend>(kind: Kind, root: &Area<DB>, m: &Mission, runs: &[&Run]) -> Result<(), String> {
    root.fill(&WHITE).err_text()?;
    match kind {
        Kind::LegCosts => return leg_costs(root, runs[0]),
        Kind::CostRatio => return cost_ratio(root, runs),
        _ => {}
    }
    let panels = root.split_evenly((1, runs.len()));
    for (k, area) in panels.iter().enumerate() {
        match kind {
            Kind::Tracks => tracks(area, m, runs, k)?,
            Kind::Separation => separation(area, m, runs, k)?,
            Kind::Uav1 => uav1(area, runs, k)?,
            Kind::Buildings => buildings(area, m, runs, k)?,
            Kind::Intruders => intruders(area, m, runs, k)?,
            Kind::Speeds => speeds(area, m, runs, k)?,
            Kind::LegCosts | Kind::CostRatio => {}
        }
    }
    Ok(())
}

fn end_time(runs: &[&Run]) -> f64 {
    runs.iter().filter_map(|r| r.samples.last()).map(|s| s.t).fold(1e-3, f64::max)
}

/// One UAV's values over time; samples missing the UAV are skipped.
fn series(run: &Run, j: usize, f: impl Fn(&results::TrackPoint) -> f64) -> Vec<(f64, f64)> {
    run.samples.iter().filter_map(|s| s.uavs.get(j).map(|u| (s.t, f(u)))).collect()
}

fn caption_style() -> TextStyle<'static> {
    (FONT, 22).into()
}

fn centered(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

fn message<DB: DrawingBackend>(area: &Area<DB>, title: &str, text: &str) -> Result<(), String> {
    let body = area.titled(title, caption_style()).err_text()?;
    let (w, h) = body.dim_in_pixel();
    body.draw(&plotters::element::Text::new(text.to_string(), (w as i32 / 2, h as i32 / 2), centered(18))).err_text()
}

/// What a legend lists: a label, a colour, and whether the line is dashed.
type Entry = (String, RGBColor, bool);

/// A legend beside the chart rather than on it, so it never hides data. Returns the chart's area.
fn with_legend<DB: DrawingBackend>(area: &Area<DB>, entries: &[Entry]) -> Result<Area<DB>, String> {
    let (w, _) = area.dim_in_pixel();
    let (chart, side) = area.split_horizontally(w.saturating_sub(150));
    for (k, (label, c, dashed)) in entries.iter().enumerate() {
        let y = 70 + 24 * k as i32;
        if *dashed {
            for x in [8, 20, 32] {
                side.draw(&PathElement::new(vec![(x, y), (x + 7, y)], c.stroke_width(2))).err_text()?;
            }
        } else {
            side.draw(&PathElement::new(vec![(8, y), (39, y)], c.stroke_width(2))).err_text()?;
        }
        let style = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        side.draw(&plotters::element::Text::new(label.clone(), (46, y), style)).err_text()?;
    }
    Ok(chart)
}

/// Waypoints shared by two or more UAVs (the middle point of the aggregation).
fn middle_points(m: &Mission) -> Vec<DVec3> {
    let mut all: Vec<DVec3> = Vec::new();
    let mut shared: Vec<DVec3> = Vec::new();
    for u in &m.uavs {
        let mut mine: Vec<DVec3> = Vec::new();
        for t in &u.tasks {
            if let Task::Waypoint { position, .. } = t
                && !mine.iter().any(|q| q.distance(*position) < 1e-6)
            {
                mine.push(*position);
            }
        }
        for p in mine {
            if all.iter().any(|q| q.distance(p) < 1e-6) {
                if !shared.iter().any(|q| q.distance(p) < 1e-6) {
                    shared.push(p);
                }
            } else {
                all.push(p);
            }
        }
    }
    shared
}

/// When the formation is worth seeing: its arrival, the leader's leg changes, the end, and the times
/// at which every UAV has a waypoint.
fn key_times(m: &Mission, t_end: f64) -> Vec<f64> {
    let mut ts: Vec<f64> = Vec::new();
    for u in &m.uavs {
        for t in &u.tasks {
            if let Task::Formation { arrive, until } = *t {
                ts.extend([arrive, until]);
            }
        }
    }
    if let Some(l) = &m.leader {
        for leg in l.legs() {
            ts.extend([leg.t0, leg.t1]);
        }
    }
    if let Some(first) = m.uavs.first() {
        for t in &first.tasks {
            if let Task::Waypoint { time, .. } = *t
                && m.uavs
                    .iter()
                    .all(|u| u.tasks.iter().any(|x| matches!(*x, Task::Waypoint { time: y, .. } if y == time)))
            {
                ts.push(time);
            }
        }
    }
    ts.retain(|t| t.is_finite() && *t > 0.0 && *t <= t_end + 1e-6);
    ts.sort_by(f64::total_cmp);
    ts.dedup_by(|a, b| (*a - *b).abs() < 1.0);
    ts
}

fn nearest_sample<'a>(run: &Run<'a>, t: f64) -> Option<&'a results::Sample> {
    let i = run.samples.partition_point(|s| s.t < t);
    [i.checked_sub(1), Some(i)]
        .into_iter()
        .flatten()
        .filter_map(|k| run.samples.get(k))
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
}

fn tracks<DB: DrawingBackend>(area: &Area<DB>, m: &Mission, runs: &[&Run], k: usize) -> Result<(), String> {
    let run = runs[k];
    // Axes: east to the right, north up, as on a map.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let mut grow = |e: f64, n: f64| {
        if e.is_finite() && n.is_finite() {
            lo = [lo[0].min(e), lo[1].min(n)];
            hi = [hi[0].max(e), hi[1].max(n)];
        }
    };
    for r in runs {
        for s in r.samples {
            for u in &s.uavs {
                grow(u.p[1], u.p[0]);
            }
        }
    }
    for b in &m.buildings {
        for q in b.footprint() {
            grow(q[1], q[0]);
        }
    }
    let intruder_lines = intruder_paths(m, end_time(runs));
    for p in intruder_lines.iter().flatten() {
        grow(p.0, p.1);
    }
    let (pw, ph) = area.dim_in_pixel();
    let (plot_w, plot_h) = ((pw as f64 - 110.0).max(50.0), (ph as f64 - 110.0).max(50.0));
    let pad = 0.04 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(10.0);
    let scale = ((hi[0] - lo[0] + 2.0 * pad) / plot_w).max((hi[1] - lo[1] + 2.0 * pad) / plot_h);
    let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let (hx, hy) = (scale * plot_w / 2.0, scale * plot_h / 2.0);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{}: tracks from above", run.label), caption_style())
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(mid[0] - hx..mid[0] + hx, mid[1] - hy..mid[1] + hy)
        .err_text()?;
    chart.configure_mesh().x_desc("y, east (m)").y_desc("x, north (m)").light_line_style(GRID).draw().err_text()?;
    // Footprints light, the cross-section at the flight altitude dark (a cone narrows with height).
    let alt = flight_altitude(runs);
    for b in &m.buildings {
        let pts: Vec<(f64, f64)> = b.footprint().iter().map(|q| (q[1], q[0])).collect();
        let mut outline = pts.clone();
        outline.extend(pts.first().copied());
        chart.draw_series(std::iter::once(Polygon::new(pts.clone(), FOOTPRINT.filled()))).err_text()?;
        let spec = b.spec();
        let shrink = match spec {
            BuildingSpec::Cone { height, .. } => 1.0 - alt / height,
            _ => 1.0,
        };
        if alt < spec.height() {
            let c = spec.center();
            let section: Vec<(f64, f64)> =
                pts.iter().map(|&(e, n)| (c[1] + (e - c[1]) * shrink, c[0] + (n - c[0]) * shrink)).collect();
            chart.draw_series(std::iter::once(Polygon::new(section, SECTION.filled()))).err_text()?;
        }
        chart.draw_series(std::iter::once(PathElement::new(outline, RGBColor(110, 110, 110)))).err_text()?;
        let c = spec.center();
        chart
            .draw_series(std::iter::once(plotters::element::Text::new(b.id().to_string(), (c[1], c[0]), centered(15))))
            .err_text()?;
    }
    for (j, id) in run.ids.iter().enumerate() {
        let c = color(j);
        let line: Vec<(f64, f64)> =
            run.samples.iter().filter_map(|s| s.uavs.get(j)).map(|u| (u.p[1], u.p[0])).collect();
        let start = line.first().copied();
        chart
            .draw_series(LineSeries::new(line, c.stroke_width(2)))
            .err_text()?
            .label(format!("UAV {id}"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart.draw_series(start.map(|p| Circle::new(p, 5, c.filled()))).err_text()?;
    }
    for (x, line) in m.intruders.iter().zip(intruder_lines) {
        let end = line.last().copied();
        let dashes = chart.draw_series(DashedLineSeries::new(line, 8, 5, INTRUDER.stroke_width(2))).err_text()?;
        if std::ptr::eq(x, &m.intruders[0]) {
            dashes
                .label("intruder (does not talk)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], INTRUDER.stroke_width(2)));
        }
        let style = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
        chart.draw_series(end.map(|p| Cross::new(p, 5, INTRUDER.stroke_width(2)))).err_text()?;
        chart
            .draw_series(end.map(|(e, n)| plotters::element::Text::new(x.id.clone(), (e + 1.0, n), style.clone())))
            .err_text()?;
    }
    if !m.buildings.is_empty() {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
            .err_text()?
            .label(format!("building at {alt:.0} m up (light: footprint)"))
            .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], SECTION.filled()));
    }
    let middles = middle_points(m);
    if !middles.is_empty() {
        chart
            .draw_series(middles.iter().map(|p| TriangleMarker::new((p.y, p.x), 9, BLACK.filled())))
            .err_text()?
            .label("middle point")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
    }
    let dx = 0.012 * 2.0 * hx;
    // Snapshots at the same place (the circle starts and ends at one point) share one label.
    let mut labels: Vec<((f64, f64), String)> = Vec::new();
    let mut first = true;
    for t in key_times(m, end_time(&[run])) {
        let Some(s) = nearest_sample(run, t) else { continue };
        let pts: Vec<(f64, f64)> = s.uavs.iter().map(|u| (u.p[1], u.p[0])).collect();
        let dots = chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, BLACK.filled()))).err_text()?;
        if first {
            dots.label("formation at key times").legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
            first = false;
        }
        let left = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        let north = pts.iter().map(|p| p.1).sum::<f64>() / pts.len().max(1) as f64;
        let at = (left - dx, north);
        match labels.iter_mut().find(|(q, _)| (q.0 - at.0).abs() < 4.0 * dx && (q.1 - at.1).abs() < 2.0 * dx) {
            Some((_, text)) => text.push_str(&format!(", {t:.0} s")),
            None => labels.push((at, format!("{t:.0} s"))),
        }
    }
    let style = TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Right, VPos::Center));
    chart
        .draw_series(labels.into_iter().map(|(at, text)| plotters::element::Text::new(text, at, style.clone())))
        .err_text()?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .err_text()
}

/// One labelled line of a distance chart, in pieces (gaps where it is undefined).
type Line = (String, RGBColor, Vec<Vec<(f64, f64)>>);

/// A log-scale distance chart over time with the collision and R_safe lines.
struct DistanceChart<'a> {
    title: String,
    y_desc: &'a str,
    lines: Vec<Line>,
    lo: f64,
    hi: f64,
    t_end: f64,
    r_collision: f64,
    r_safe: f64,
}

impl DistanceChart<'_> {
    fn draw<DB: DrawingBackend>(self, area: &Area<DB>) -> Result<(), String> {
        let (lo, hi) = (self.lo, self.hi.max(self.lo * 10.0));
        let limits = [(self.r_collision, BLACK, "collision"), (self.r_safe, RGBColor(130, 130, 130), "R_safe")];
        let mut entries: Vec<Entry> = self.lines.iter().map(|l| (l.0.clone(), l.1, false)).collect();
        entries.extend(limits.iter().map(|&(r, c, what)| (format!("{what} ({r} m)"), c, true)));
        let area = with_legend(area, &entries)?;
        let mut chart = ChartBuilder::on(&area)
            .caption(&self.title, caption_style())
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .build_cartesian_2d(0.0..self.t_end, (lo..hi).log_scale())
            .err_text()?;
        chart.configure_mesh().x_desc("time (s)").y_desc(self.y_desc).light_line_style(GRID).draw().err_text()?;
        for (_, c, pieces) in self.lines {
            for piece in pieces {
                chart
                    .draw_series(LineSeries::new(piece.into_iter().map(|(t, d)| (t, d.max(lo))), c.stroke_width(2)))
                    .err_text()?;
            }
        }
        for (r, c, _) in limits {
            chart
                .draw_series(DashedLineSeries::new(vec![(0.0, r), (self.t_end, r)], 10, 6, c.stroke_width(2)))
                .err_text()?;
        }
        Ok(())
    }
}

fn bounds(lines: &[Line]) -> (f64, f64) {
    let ds = lines.iter().flat_map(|l| l.2.iter().flatten().map(|p| p.1)).filter(|d| d.is_finite());
    ds.fold((f64::INFINITY, 0.0_f64), |(lo, hi), d| (lo.min(d), hi.max(d)))
}

fn separation_lines(run: &Run) -> (u32, Vec<Line>) {
    let focus = run.ids.iter().position(|&id| Some(id) == run.closest).unwrap_or(0);
    let lines = (0..run.ids.len())
        .filter(|&j| j != focus)
        .map(|j| {
            let d: Vec<(f64, f64)> = run
                .samples
                .iter()
                .filter_map(|s| {
                    let (a, b) = (s.uavs.get(focus)?, s.uavs.get(j)?);
                    Some((s.t, DVec3::from_array(a.p).distance(DVec3::from_array(b.p))))
                })
                .collect();
            (format!("to UAV {}", run.ids[j]), color(j), vec![d])
        })
        .collect();
    (run.ids.get(focus).copied().unwrap_or(0), lines)
}

fn separation<DB: DrawingBackend>(area: &Area<DB>, m: &Mission, runs: &[&Run], k: usize) -> Result<(), String> {
    let (lo, hi) = runs
        .iter()
        .map(|r| bounds(&separation_lines(r).1))
        .fold((f64::INFINITY, 0.0_f64), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let (focus, lines) = separation_lines(runs[k]);
    let p = &m.config.params;
    if lines.is_empty() {
        return message(area, &format!("{}: separation", runs[k].label), "a single UAV: no separation to plot");
    }
    DistanceChart {
        title: format!("{}: distance from UAV {focus} to the others", runs[k].label),
        y_desc: "distance (m, log scale)",
        lines,
        lo: (lo * 0.7).min(p.r_collision * 0.5).max(1e-2),
        hi: hi * 1.3,
        t_end: end_time(runs),
        r_collision: p.r_collision,
        r_safe: p.r_safe,
    }
    .draw(area)
}

/// Horizontal distance from `p` to the building's cross-section at p's altitude (0 inside it);
/// None when `p` is above its roof.
pub fn horizontal_distance(b: &BuildingSpec, p: DVec3) -> Option<f64> {
    let alt = (-p.z).max(0.0);
    if alt > b.height() {
        return None;
    }
    let c = b.center();
    let (dx, dy) = (p.x - c[0], p.y - c[1]);
    Some(match b {
        BuildingSpec::Cuboid { size, yaw_deg, .. } => {
            let (s, co) = yaw_deg.to_radians().sin_cos();
            let (u, v) = (co * dx + s * dy, -s * dx + co * dy);
            (u.abs() - size[0] / 2.0).max(0.0).hypot((v.abs() - size[1] / 2.0).max(0.0))
        }
        BuildingSpec::Cone { radius, height, .. } => (dx.hypot(dy) - radius * (1.0 - alt / height)).max(0.0),
        BuildingSpec::Cylinder { radius, .. } => (dx.hypot(dy) - radius).max(0.0),
    })
}

fn building_lines(m: &Mission, run: &Run) -> Vec<Line> {
    (0..run.ids.len())
        .map(|j| {
            let mut pieces: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for s in run.samples {
                let Some(u) = s.uavs.get(j) else { continue };
                let p = DVec3::from_array(u.p);
                let d = m.buildings.iter().filter_map(|b| horizontal_distance(b.spec(), p)).reduce(f64::min);
                match (d, pieces.last_mut()) {
                    (Some(d), Some(last)) => last.push((s.t, d)),
                    (None, Some(last)) if !last.is_empty() => pieces.push(Vec::new()),
                    _ => {}
                }
            }
            pieces.retain(|p| !p.is_empty());
            (format!("UAV {}", run.ids[j]), color(j), pieces)
        })
        .collect()
}

fn buildings<DB: DrawingBackend>(area: &Area<DB>, m: &Mission, runs: &[&Run], k: usize) -> Result<(), String> {
    let title = format!("{}: horizontal distance to the nearest building", runs[k].label);
    if m.buildings.is_empty() {
        return message(area, &title, "no buildings in this mission");
    }
    distance_panel(area, m, runs, k, title, "horizontal distance (m, log scale)", |r| building_lines(m, r))
}

/// A log-scale distance chart of run `k` on axes shared by all `runs`, with the collision radius
/// and R_safe drawn.
fn distance_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    m: &Mission,
    runs: &[&Run],
    k: usize,
    title: String,
    y_desc: &'static str,
    lines: impl Fn(&Run) -> Vec<Line>,
) -> Result<(), String> {
    let (lo, hi) =
        runs.iter().map(|r| bounds(&lines(r))).fold((f64::INFINITY, 0.0_f64), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let p = &m.config.params;
    DistanceChart {
        title,
        y_desc,
        lines: lines(runs[k]),
        lo: (lo * 0.7).min(p.r_collision * 0.5).max(1e-2),
        hi: (hi * 1.3).max(p.r_safe * 10.0),
        t_end: end_time(runs),
        r_collision: p.r_collision,
        r_safe: p.r_safe,
    }
    .draw(area)
}

/// Each intruder's ground track (east, north) from 0 to `t_end`, every 0.25 s.
fn intruder_paths(m: &Mission, t_end: f64) -> Vec<Vec<(f64, f64)>> {
    let n = (t_end / 0.25).ceil() as usize;
    m.intruders
        .iter()
        .map(|x| {
            (0..=n)
                .map(|i| {
                    let p = x.state((i as f64 * 0.25).min(t_end)).p;
                    (p.y, p.x)
                })
                .collect()
        })
        .collect()
}

fn intruder_lines(m: &Mission, run: &Run) -> Vec<Line> {
    (0..run.ids.len())
        .map(|j| {
            let d: Vec<(f64, f64)> = run
                .samples
                .iter()
                .filter_map(|s| {
                    let p = DVec3::from_array(s.uavs.get(j)?.p);
                    let d = m.intruders.iter().map(|x| x.state(s.t).p.distance(p) - x.radius).reduce(f64::min)?;
                    Some((s.t, d))
                })
                .collect();
            (format!("UAV {}", run.ids[j]), color(j), vec![d])
        })
        .collect()
}

fn intruders<DB: DrawingBackend>(area: &Area<DB>, m: &Mission, runs: &[&Run], k: usize) -> Result<(), String> {
    let title = format!("{}: distance to the nearest intruder's surface", runs[k].label);
    if m.intruders.is_empty() {
        return message(area, &title, "no intruders in this mission");
    }
    distance_panel(area, m, runs, k, title, "distance (m, log scale)", |r| intruder_lines(m, r))
}

fn speeds<DB: DrawingBackend>(area: &Area<DB>, m: &Mission, runs: &[&Run], k: usize) -> Result<(), String> {
    let run = runs[k];
    let v_max = m.config.params.v_max;
    let speed = |u: &results::TrackPoint| DVec3::from_array(u.v).length();
    let top = runs.iter().flat_map(|r| r.samples.iter().flat_map(|s| s.uavs.iter().map(speed))).fold(v_max, f64::max);
    let t_end = end_time(runs);
    let red = RGBColor(200, 0, 0);
    let mut entries: Vec<Entry> =
        run.ids.iter().enumerate().map(|(j, id)| (format!("UAV {id}"), color(j), false)).collect();
    entries.push((format!("v_max ({v_max} m/s)"), red, true));
    let area = with_legend(area, &entries)?;
    let mut chart = ChartBuilder::on(&area)
        .caption(format!("{}: speed of each UAV", run.label), caption_style())
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..t_end, 0.0..top * 1.1)
        .err_text()?;
    chart.configure_mesh().x_desc("time (s)").y_desc("speed (m/s)").light_line_style(GRID).draw().err_text()?;
    for j in 0..run.ids.len() {
        chart.draw_series(LineSeries::new(series(run, j, speed), color(j).stroke_width(2))).err_text()?;
    }
    chart
        .draw_series(DashedLineSeries::new(vec![(0.0, v_max), (t_end, v_max)], 10, 6, red.stroke_width(2)))
        .err_text()?;
    Ok(())
}

type Component = (&'static str, fn(&results::TrackPoint) -> f64, fn(&results::TrackPoint) -> f64);

/// North, east and altitude (up), then their rates: what a reader compares with the reference.
const COMPONENTS: [Component; 6] = [
    ("x, north (m)", |u| u.p[0], |u| u.p_ref[0]),
    ("y, east (m)", |u| u.p[1], |u| u.p_ref[1]),
    ("altitude (m)", |u| -u.p[2], |u| -u.p_ref[2]),
    ("v north (m/s)", |u| u.v[0], |u| u.v_ref[0]),
    ("v east (m/s)", |u| u.v[1], |u| u.v_ref[1]),
    ("climb rate (m/s)", |u| -u.v[2], |u| -u.v_ref[2]),
];

fn uav1<DB: DrawingBackend>(area: &Area<DB>, runs: &[&Run], k: usize) -> Result<(), String> {
    let run = runs[k];
    let id = run.ids.first().copied().unwrap_or(1);
    let title = format!("{}: UAV {id} (solid, colour) against its reference (dashed, black)", run.label);
    let body = area.titled(&title, caption_style()).err_text()?;
    let cells = body.split_evenly((2, 3));
    let t_end = end_time(runs);
    for (cell, (name, flown, wanted)) in cells.iter().zip(COMPONENTS) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for r in runs {
            for s in r.samples {
                if let Some(u) = s.uavs.first() {
                    for v in [flown(u), wanted(u)] {
                        lo = lo.min(v);
                        hi = hi.max(v);
                    }
                }
            }
        }
        let pad = ((hi - lo) * 0.08).max(0.5);
        let mut chart = ChartBuilder::on(cell)
            .caption(name, (FONT, 16))
            .margin(8)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..t_end, lo - pad..hi + pad)
            .err_text()?;
        chart.configure_mesh().x_desc("time (s)").light_line_style(GRID).label_style((FONT, 12)).draw().err_text()?;
        chart.draw_series(LineSeries::new(series(run, 0, flown), color(0).stroke_width(2))).err_text()?;
        chart.draw_series(DashedLineSeries::new(series(run, 0, wanted), 6, 4, BLACK.stroke_width(1))).err_text()?;
    }
    Ok(())
}

fn leg_label(l: &results::LegCost, with_task: bool) -> String {
    let task = if with_task { format!("task {} ", l.task) } else { String::new() };
    format!("{task}{:.0}–{:.0} s {}", l.t0_s, l.t1_s, l.kind)
}

/// Bars with a label under each and the value above it.
fn bars<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    y_desc: &str,
    bars: &[(String, f64, RGBColor)],
    line_at: Option<f64>,
) -> Result<(), String> {
    let n = bars.len();
    let top =
        bars.iter().map(|b| b.1).filter(|v| v.is_finite()).fold(line_at.unwrap_or(0.0), f64::max).max(1e-9) * 1.18;
    let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
    let at = move |x: &f64| -> String {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            labels.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, caption_style())
        .margin(20)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, 0.0..top)
        .err_text()?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n + 1)
        .x_label_formatter(&at)
        .x_label_style((FONT, 14))
        .y_desc(y_desc)
        .light_line_style(GRID)
        .draw()
        .err_text()?;
    for (i, (_, v, c)) in bars.iter().enumerate() {
        if !v.is_finite() {
            continue;
        }
        let x = i as f64;
        chart.draw_series(std::iter::once(Rectangle::new([(x - 0.32, 0.0), (x + 0.32, *v)], c.filled()))).err_text()?;
        let above = TextStyle::from((FONT, 15).into_font()).pos(Pos::new(HPos::Center, VPos::Bottom));
        chart
            .draw_series(std::iter::once(plotters::element::Text::new(format!("{v:.3}"), (x, *v + top * 0.01), above)))
            .err_text()?;
    }
    if let Some(y) = line_at {
        chart
            .draw_series(DashedLineSeries::new(vec![(-0.5, y), (n as f64 - 0.5, y)], 10, 6, BLACK.stroke_width(1)))
            .err_text()?;
    }
    Ok(())
}

fn leg_costs<DB: DrawingBackend>(area: &Area<DB>, run: &Run) -> Result<(), String> {
    let title = format!("{}: eq. 19 cost per tracking leg", run.label);
    if run.legs.is_empty() {
        return message(area, &title, "no tracking tasks in this mission");
    }
    let with_task = run.legs.iter().any(|l| l.task != run.legs[0].task);
    let b: Vec<(String, f64, RGBColor)> =
        run.legs.iter().map(|l| (leg_label(l, with_task), l.cost, color(0))).collect();
    bars(area, &title, "cost (eq. 19, summed over UAVs)", &b, None)
}

fn cost_ratio<DB: DrawingBackend>(area: &Area<DB>, runs: &[&Run]) -> Result<(), String> {
    let (Some(a), Some(b)) = (runs.first(), runs.get(1)) else {
        return message(area, "cost ratio", "two runs are needed for a ratio");
    };
    let title = format!("Cost ratio {} / {} (eq. 19)", a.label, b.label);
    let ratio = |x: f64, y: f64| if y.abs() > 0.0 && x.is_finite() && y.is_finite() { x / y } else { f64::NAN };
    let paint = |r: f64| if r < 1.0 { RGBColor(44, 160, 44) } else { RGBColor(214, 39, 40) };
    let with_task = a.legs.iter().any(|l| l.task != a.legs[0].task);
    let mut out: Vec<(String, f64, RGBColor)> = Vec::new();
    for l in a.legs {
        if let Some(o) = b.legs.iter().find(|o| o.task == l.task && o.leg == l.leg) {
            let r = ratio(l.cost, o.cost);
            out.push((leg_label(l, with_task), r, paint(r)));
        }
    }
    if !out.is_empty() {
        // Summed in the metrics' order, so it is the metrics' `cost.tracking` to the bit.
        let tracking = |r: &Run| r.legs.iter().map(|l| l.cost).fold(0.0, |x, y| x + y);
        let r = ratio(tracking(a), tracking(b));
        out.push(("all tracking".to_string(), r, paint(r)));
    }
    let r = ratio(a.cost_total, b.cost_total);
    out.push(("whole mission".to_string(), r, paint(r)));
    bars(area, &title, "cost ratio", &out, Some(1.0))
}

/// One curve of a scale panel: its label, colour and points (N, value).
type Curve = (String, RGBColor, Vec<(f64, f64)>);

/// The scale curves (`launcher scale`): real-time factor, local solve times, broadcasts heard
/// per agent and peak memory against the number of UAVs, in process and as processes, on log axes.
pub(crate) fn scale<DB: DrawingBackend>(root: &Area<DB>, points: &[results::scale::ScalePoint]) -> Result<(), String> {
    use results::RunMode;
    root.fill(&WHITE).err_text()?;
    let panels = root.split_evenly((2, 2));
    let n_max = points.iter().map(|p| p.uavs).max().unwrap_or(10) as f64;
    // A mode's points of one quantity, by N; a point without it is left out, not drawn at zero.
    let by_mode = |mode: RunMode, f: fn(&results::scale::ScalePoint) -> Option<f64>| -> Vec<(f64, f64)> {
        let mut v: Vec<(f64, f64)> =
            points.iter().filter(|p| p.mode == mode).filter_map(|p| Some((p.uavs as f64, f(p)?))).collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    };
    let (ip, mp) = (color(0), color(1));
    let rtf: Vec<Curve> = vec![
        ("in process".into(), ip, by_mode(RunMode::InProcess, |p| Some(p.real_time_factor))),
        ("as processes".into(), mp, by_mode(RunMode::MultiProcess, |p| Some(p.real_time_factor))),
    ];
    let solve: Vec<Curve> = vec![
        ("median, in process".into(), ip, by_mode(RunMode::InProcess, |p| Some(p.solve_median_ms))),
        ("p99, in process".into(), color(2), by_mode(RunMode::InProcess, |p| Some(p.solve_p99_ms))),
        ("median, processes".into(), mp, by_mode(RunMode::MultiProcess, |p| Some(p.solve_median_ms))),
        ("p99, processes".into(), color(3), by_mode(RunMode::MultiProcess, |p| Some(p.solve_p99_ms))),
    ];
    let heard: Vec<Curve> = vec![
        ("heard, in process".into(), ip, by_mode(RunMode::InProcess, |p| Some(p.heard_per_agent))),
        ("sent, in process".into(), color(2), by_mode(RunMode::InProcess, |p| Some(p.sent_per_agent))),
        ("on cell keys, processes".into(), mp, by_mode(RunMode::MultiProcess, |p| p.on_cell_keys_per_agent)),
    ];
    let memory: Vec<Curve> = vec![
        ("world, in process".into(), ip, by_mode(RunMode::InProcess, |p| p.world_peak_rss_mb)),
        ("world-sim".into(), mp, by_mode(RunMode::MultiProcess, |p| p.world_peak_rss_mb)),
        ("largest agent".into(), color(3), by_mode(RunMode::MultiProcess, |p| p.agent_peak_rss_mb)),
    ];
    let targets = [(1.0, "1x"), (5.0, "5x")];
    scale_panel(&panels[0], "Real-time factor", "simulated s per wall s", n_max, &rtf, &targets)?;
    scale_panel(&panels[1], "Local solve time", "ms", n_max, &solve, &[])?;
    // Issue 13's target: under a tenth of the 8 557 received per agent at 100 UAVs before.
    let messages = [(855.7, "at 100 UAVs")];
    scale_panel(&panels[2], "Broadcasts per agent", "messages over the run", n_max, &heard, &messages)?;
    scale_panel(&panels[3], "Peak memory", "MB resident", n_max, &memory, &[(15.0, "15 MB")])
}

fn scale_panel<DB: DrawingBackend>(
    area: &Area<DB>,
    title: &str,
    y_desc: &str,
    n_max: f64,
    curves: &[Curve],
    targets: &[(f64, &str)],
) -> Result<(), String> {
    let values = curves.iter().flat_map(|c| c.2.iter().map(|p| p.1)).chain(targets.iter().map(|t| t.0));
    let (lo, hi) = values.filter(|v| *v > 0.0).fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo.is_finite() { (lo / 2.0, hi * 2.0) } else { (0.1, 10.0) };
    let mut entries: Vec<Entry> =
        curves.iter().filter(|c| !c.2.is_empty()).map(|c| (c.0.clone(), c.1, false)).collect();
    entries.extend(targets.iter().map(|t| (format!("target {}", t.1), RGBColor(120, 120, 120), true)));
    let area = with_legend(area, &entries)?;
    let mut chart = ChartBuilder::on(&area)
        .caption(title, caption_style())
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d((5.0..n_max * 1.5).log_scale(), (lo..hi).log_scale())
        .err_text()?;
    chart.configure_mesh().x_desc("UAVs").y_desc(y_desc).light_line_style(GRID).draw().err_text()?;
    for (_, c, pts) in curves {
        chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2))).err_text()?;
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled()))).err_text()?;
    }
    for &(v, _) in targets {
        let grey = RGBColor(120, 120, 120);
        chart
            .draw_series(DashedLineSeries::new(vec![(5.0, v), (n_max * 1.5, v)], 10, 6, grey.stroke_width(2)))
            .err_text()?;
    }
    Ok(())
}
