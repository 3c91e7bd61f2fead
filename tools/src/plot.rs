//! PNG plots of planned and executed walks (not core: this module writes files).
//!
//! [`plot_walk`] draws one picture of about 1600×1000 px, in the spirit of the seed's
//! figures 2.4, 2.6 and 2.8: on the left a top view (world x–y, equal axis scale) with the
//! footprint rectangles (left blue, right red, yaw honoured) and the VRP, DCM and CoM paths;
//! on the right the x, y and z components of VRP, DCM and CoM against time. A measured walk,
//! when given, is drawn dashed over the plan (its CoM and DCM in the top view; CoM, DCM and
//! commanded VRP in the time plots).
//!
//! The picture is rendered to a temporary file next to the target and renamed over it only
//! on success, so an error never leaves a partial or stale-looking file behind.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;
use thiserror::Error;

use crate::core::check::{positive, InvalidValue};
use crate::core::swing::FootMotion;
use crate::core::types::{Feet, FootPose, Side, TrajectorySample, Vec3};
use crate::fsutil::{write_atomically, AtomicWriteError};

/// Picture size \[px\] (width, height).
pub const PLOT_SIZE: (u32, u32) = (1600, 1000);

/// One sample of a measured (simulated or estimated) walk, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExecutedSample {
    /// Time since the start of the plan \[s\].
    pub time: f64,
    /// Measured CoM position x \[m\].
    pub com_position: Vec3,
    /// Measured DCM ξ = x + b ẋ (2.1) \[m\].
    pub dcm: Vec3,
    /// VRP commanded by the tracking law \[m\].
    pub commanded_vrp: Vec3,
}

/// Everything one walk picture shows.
#[derive(Clone, Copy, Debug)]
pub struct WalkPlot<'a> {
    /// Title printed above the picture.
    pub title: &'a str,
    /// The footholds of the plan, world frame.
    pub footprints: &'a [(Side, FootPose)],
    /// Sole length (heel → toe) \[m\] of the drawn rectangles.
    pub foot_length: f64,
    /// Sole width \[m\] of the drawn rectangles.
    pub foot_width: f64,
    /// The planned trajectory, in time order.
    pub planned: &'a [TrajectorySample],
    /// The measured walk, in time order, if there is one.
    pub executed: Option<&'a [ExecutedSample]>,
    /// The feet's planned motion at the times of `planned` (world frame); empty: no foot-height
    /// panel.
    pub feet: &'a [Feet<FootMotion>],
}

/// Why a walk could not be drawn. Nothing is written when this is returned.
#[derive(Debug, Error)]
pub enum PlotError {
    /// The planned trajectory has no samples.
    #[error("the planned trajectory is empty")]
    EmptyPlan,
    /// A number to be drawn is NaN or infinite.
    #[error("{field} of sample {index} is not finite")]
    NonFinite {
        /// Which quantity, e.g. "planned dcm".
        field: &'static str,
        /// Index of the sample (or footprint) in its slice.
        index: usize,
    },
    /// The foot rectangle's `length` or `width` \[m\] is not finite and > 0.
    #[error("foot {0}")]
    InvalidFoot(InvalidValue),
    /// The DejaVu Sans font could not be registered with plotters.
    #[error("the DejaVu Sans font could not be loaded")]
    Font,
    /// Drawing or encoding the picture failed.
    #[error("drawing failed: {message}")]
    Draw {
        /// What plotters reported.
        message: String,
    },
    /// The picture could not be put in place (no file name, or syncing or renaming failed).
    #[error(transparent)]
    File(#[from] AtomicWriteError),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> PlotError {
        PlotError::Draw {
            message: e.to_string(),
        }
    }
}

/// The font family every text uses; DejaVu Sans is registered under this name.
pub(crate) const FONT: &str = "sans-serif";

/// Registers DejaVu Sans (regular and bold) with plotters, once per process.
pub(crate) fn register_fonts() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular()).is_ok()
            && plotters::style::register_font(FONT, FontStyle::Bold, dejavu::sans::bold()).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font)
    }
}

const LEFT_FOOT: RGBColor = RGBColor(31, 119, 180);
const RIGHT_FOOT: RGBColor = RGBColor(214, 39, 40);
const VRP: RGBColor = RGBColor(44, 160, 44);
const DCM: RGBColor = RGBColor(255, 127, 14);
const COM: RGBColor = RGBColor(40, 40, 40);
const EXECUTED_COM: RGBColor = RGBColor(148, 103, 189);
const EXECUTED_DCM: RGBColor = RGBColor(140, 86, 75);
const COMMANDED_VRP: RGBColor = RGBColor(23, 190, 207);

fn check_finite(field: &'static str, index: usize, values: &[f64]) -> Result<(), PlotError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(PlotError::NonFinite { field, index })
    }
}

fn validate(walk: &WalkPlot<'_>) -> Result<(), PlotError> {
    if walk.planned.is_empty() {
        return Err(PlotError::EmptyPlan);
    }
    positive("length", walk.foot_length)
        .and(positive("width", walk.foot_width))
        .map_err(PlotError::InvalidFoot)?;
    for (i, (_, pose)) in walk.footprints.iter().enumerate() {
        check_finite("footprint pose", i, pose.position.as_slice())?;
        check_finite("footprint yaw", i, &[pose.yaw])?;
    }
    for (i, s) in walk.planned.iter().enumerate() {
        check_finite("planned time", i, &[s.time])?;
        check_finite("planned com_position", i, s.com_position.as_slice())?;
        check_finite("planned dcm", i, s.dcm.as_slice())?;
        check_finite("planned vrp", i, s.vrp.as_slice())?;
    }
    for (i, s) in walk.executed.unwrap_or(&[]).iter().enumerate() {
        check_finite("executed time", i, &[s.time])?;
        check_finite("executed com_position", i, s.com_position.as_slice())?;
        check_finite("executed dcm", i, s.dcm.as_slice())?;
        check_finite("executed commanded_vrp", i, s.commanded_vrp.as_slice())?;
    }
    Ok(())
}

/// Corners of a foot rectangle in the world x–y plane, closed (first corner repeated).
fn foot_corners(pose: &FootPose, length: f64, width: f64) -> [(f64, f64); 5] {
    let f = pose.forward() * (0.5 * length);
    let l = pose.leftward() * (0.5 * width);
    let c = pose.position;
    let p = |v: Vec3| (v.x, v.y);
    [
        p(c + f + l),
        p(c - f + l),
        p(c - f - l),
        p(c + f - l),
        p(c + f + l),
    ]
}

/// Smallest and largest of the values, widened so the range is at least `min_span` and has
/// a 5 % margin each side.
pub(crate) fn padded_range(values: impl Iterator<Item = f64>, min_span: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo)).max(0.5 * min_span) * 1.05;
    (mid - half, mid + half)
}

/// Draws the walk into a PNG at `path` (about [`PLOT_SIZE`] pixels). Renders to a temporary
/// file in the same directory and renames it into place on success; on error nothing is
/// left behind and an existing file at `path` is untouched.
pub fn plot_walk(path: &Path, walk: &WalkPlot<'_>) -> Result<(), PlotError> {
    validate(walk)?;
    register_fonts()?;
    // The temporary file keeps the extension, from which the bitmap encoder picks the format.
    write_atomically(path, |tmp| render(tmp, walk))
}

/// Width \[px\] of the top view and of the legend column at the right edge.
const TOP_VIEW_WIDTH: u32 = 720;
const LEGEND_WIDTH: u32 = 210;
/// Height \[px\] of the title strip.
const TITLE_HEIGHT: u32 = 56;

/// A chart with metre (or second) axes on the bitmap backend.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The planned quantities: legend label, colour, and the vector drawn \[m\].
type PlannedLine = (&'static str, RGBColor, fn(&TrajectorySample) -> Vec3);
const PLANNED: [PlannedLine; 3] = [
    ("VRP (planned)", VRP, |s| s.vrp),
    ("DCM (planned)", DCM, |s| s.dcm),
    ("CoM (planned)", COM, |s| s.com_position),
];
/// The measured quantities, drawn dashed.
type MeasuredLine = (&'static str, RGBColor, fn(&ExecutedSample) -> Vec3);
const MEASURED: [MeasuredLine; 3] = [
    ("VRP (commanded)", COMMANDED_VRP, |s| s.commanded_vrp),
    ("DCM (executed)", EXECUTED_DCM, |s| s.dcm),
    ("CoM (executed)", EXECUTED_COM, |s| s.com_position),
];

/// Tick label with two decimals and no "-0.00".
pub(crate) fn tick(v: &f64) -> String {
    let v = if v.abs() < 5e-3 { 0.0 } else { *v };
    format!("{v:.2}")
}

fn render(tmp: &Path, walk: &WalkPlot<'_>) -> Result<(), PlotError> {
    let root = BitMapBackend::new(tmp, PLOT_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (title, body) = root.split_vertically(TITLE_HEIGHT);
    let title_style = (FONT, 30)
        .into_font()
        .style(FontStyle::Bold)
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    title.draw_text(
        walk.title,
        &title_style,
        (PLOT_SIZE.0 as i32 / 2, TITLE_HEIGHT as i32 / 2),
    )?;
    let (top_view, rest) = body.split_horizontally(TOP_VIEW_WIDTH);
    let (time_plots, legend) = rest.split_horizontally(PLOT_SIZE.0 - TOP_VIEW_WIDTH - LEGEND_WIDTH);
    draw_top_view(&top_view, walk)?;
    let with_feet = !walk.feet.is_empty();
    let rows = time_plots.split_evenly((if with_feet { 4 } else { 3 }, 1));
    for (axis, area) in rows.iter().enumerate().take(3) {
        draw_time_plot(area, walk, axis)?;
    }
    if let Some(area) = rows.get(3).filter(|_| with_feet) {
        draw_foot_heights(area, walk)?;
    }
    draw_legend(&legend, walk.executed.is_some_and(|e| !e.is_empty()))?;
    root.present()?;
    Ok(())
}

/// Draws the planned lines (solid) and the measured ones (dashed) on a chart, each sample
/// mapped to a chart point by `point(time, vector)`.
fn draw_paths(
    chart: &mut Chart<'_, '_>,
    walk: &WalkPlot<'_>,
    point: impl Fn(f64, Vec3) -> (f64, f64),
) -> Result<(), PlotError> {
    for (_, colour, get) in PLANNED {
        let points = walk.planned.iter().map(|s| point(s.time, get(s)));
        chart.draw_series(LineSeries::new(points, colour.stroke_width(2)))?;
    }
    for (_, colour, get) in MEASURED {
        let executed = walk.executed.unwrap_or(&[]);
        if executed.is_empty() {
            continue;
        }
        let points: Vec<(f64, f64)> = executed.iter().map(|s| point(s.time, get(s))).collect();
        chart.draw_series(DashedLineSeries::new(points, 8, 5, colour.stroke_width(2)))?;
    }
    Ok(())
}

/// One legend for the whole picture, in its own column so it never hides data.
fn draw_legend(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    with_measured: bool,
) -> Result<(), PlotError> {
    let text = (FONT, 17).into_font().color(&BLACK);
    let mut y = 60;
    let mut row = |draw: &dyn Fn(i32) -> Result<(), PlotError>, label: &str| {
        draw(y)?;
        area.draw_text(
            label,
            &text.pos(Pos::new(HPos::Left, VPos::Center)),
            (48, y),
        )?;
        y += 30;
        Ok::<(), PlotError>(())
    };
    for (colour, label) in [(LEFT_FOOT, "left foot"), (RIGHT_FOOT, "right foot")] {
        let swatch = |y: i32| -> Result<(), PlotError> {
            area.draw(&Rectangle::new(
                [(8, y - 8), (38, y + 8)],
                colour.mix(0.25).filled(),
            ))?;
            area.draw(&Rectangle::new(
                [(8, y - 8), (38, y + 8)],
                colour.stroke_width(2),
            ))?;
            Ok(())
        };
        row(&swatch, label)?;
    }
    for (label, colour, _) in PLANNED {
        let line = |y: i32| -> Result<(), PlotError> {
            area.draw(&PathElement::new([(8, y), (38, y)], colour.stroke_width(3)))?;
            Ok(())
        };
        row(&line, label)?;
    }
    if with_measured {
        for (label, colour, _) in MEASURED {
            let dashes = |y: i32| -> Result<(), PlotError> {
                for x in [8, 24] {
                    area.draw(&PathElement::new(
                        [(x, y), (x + 10, y)],
                        colour.stroke_width(3),
                    ))?;
                }
                Ok(())
            };
            row(&dashes, label)?;
        }
    }
    Ok(())
}

/// Top view: footprints and the VRP, DCM and CoM paths; equal x and y scale.
fn draw_top_view(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    walk: &WalkPlot<'_>,
) -> Result<(), PlotError> {
    let area = area.titled("Top view", (FONT, 22))?;
    let corners: Vec<(Side, [(f64, f64); 5])> = walk
        .footprints
        .iter()
        .map(|(side, pose)| (*side, foot_corners(pose, walk.foot_length, walk.foot_width)))
        .collect();
    let executed = walk.executed.unwrap_or(&[]);
    let planned_points = walk
        .planned
        .iter()
        .flat_map(|s| [s.vrp, s.dcm, s.com_position]);
    let executed_points = executed
        .iter()
        .flat_map(|s| [s.commanded_vrp, s.dcm, s.com_position]);
    let points = || {
        corners.iter().flat_map(|(_, c)| c.iter().copied()).chain(
            planned_points
                .clone()
                .chain(executed_points.clone())
                .map(|v| (v.x, v.y)),
        )
    };
    let (mut x0, mut x1) = padded_range(points().map(|p| p.0), 0.3);
    let (mut y0, mut y1) = padded_range(points().map(|p| p.1), 0.3);

    // Equal scale: measure the plotting area once, then widen the narrower range so that one
    // metre spans as many pixels along x as along y.
    let builder = |x: (f64, f64), y: (f64, f64)| {
        ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
    };
    let (w, h) = builder((x0, x1), (y0, y1))?.plotting_area().dim_in_pixel();
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let metres_per_px = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    (x0, x1) = (cx - 0.5 * metres_per_px * w, cx + 0.5 * metres_per_px * w);
    (y0, y1) = (cy - 0.5 * metres_per_px * h, cy + 0.5 * metres_per_px * h);
    let mut chart = builder((x0, x1), (y0, y1))?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;

    for (side, colour) in [(Side::Left, LEFT_FOOT), (Side::Right, RIGHT_FOOT)] {
        let feet = || corners.iter().filter(move |(s, _)| *s == side);
        chart.draw_series(
            feet().map(|(_, c)| Polygon::new(c[..4].to_vec(), colour.mix(0.18).filled())),
        )?;
        chart.draw_series(
            feet().map(|(_, c)| PathElement::new(c.to_vec(), colour.stroke_width(2))),
        )?;
    }
    draw_paths(&mut chart, walk, |_, v| (v.x, v.y))
}

/// One time plot: component `axis` (0 = x, 1 = y, 2 = z) of VRP, DCM and CoM against time.
fn draw_time_plot(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    walk: &WalkPlot<'_>,
    axis: usize,
) -> Result<(), PlotError> {
    let name = ["x", "y", "z"].get(axis).copied().unwrap_or("?");
    let executed = walk.executed.unwrap_or(&[]);
    let component = |v: Vec3| v.get(axis).copied().unwrap_or(0.0);
    let times = walk
        .planned
        .iter()
        .map(|s| s.time)
        .chain(executed.iter().map(|s| s.time));
    let span = time_span(times);
    let values = walk
        .planned
        .iter()
        .flat_map(|s| [s.vrp, s.dcm, s.com_position])
        .chain(
            executed
                .iter()
                .flat_map(|s| [s.commanded_vrp, s.dcm, s.com_position]),
        )
        .map(component);
    let mut chart = time_chart(
        area,
        span,
        padded_range(values, 0.1),
        &format!("{name} [m]"),
    )?;
    draw_paths(&mut chart, walk, |t, v| (t, component(v)))
}

/// The first and last of `times` \[s\] (one second from the first when they are equal).
fn time_span(times: impl Iterator<Item = f64>) -> (f64, f64) {
    let (t0, t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
        (lo.min(t), hi.max(t))
    });
    if t1 > t0 {
        (t0, t1)
    } else {
        (t0, t0 + 1.0)
    }
}

/// A chart of time `(t0, t1)` \[s\] against values `(v0, v1)` labelled `y_desc`, its mesh drawn.
fn time_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    (t0, t1): (f64, f64),
    (v0, v1): (f64, f64),
    y_desc: &str,
) -> Result<Chart<'a, 'b>, PlotError> {
    let mut chart = ChartBuilder::on(area)
        .margin(10)
        .margin_right(20)
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, v0..v1)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc(y_desc)
        .y_label_formatter(&tick)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    Ok(chart)
}

/// The height \[m\] of each sole centre against time: the swings (docs/theory.md §2.6).
fn draw_foot_heights(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    walk: &WalkPlot<'_>,
) -> Result<(), PlotError> {
    let span = time_span(walk.planned.iter().map(|s| s.time));
    let heights = walk
        .feet
        .iter()
        .flat_map(|f| [f.left.position.z, f.right.position.z]);
    let mut chart = time_chart(area, span, padded_range(heights, 0.02), "sole z [m]")?;
    for (side, colour) in [(Side::Left, LEFT_FOOT), (Side::Right, RIGHT_FOOT)] {
        let line = walk
            .planned
            .iter()
            .zip(walk.feet)
            .map(|(s, f)| (s.time, f[side].position.z));
        chart.draw_series(LineSeries::new(line, colour.stroke_width(2)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::types::{FootContact, SupportPhase};
    use crate::fsutil::temp_dir;

    /// Four steps forward, 0.25 m long, feet ±0.09 m; the last two turn by 0.2 rad. The
    /// "trajectory" is synthetic (smooth sway towards each foot), not a DCM plan: the plot
    /// only has to draw it.
    fn synthetic_walk() -> (
        Vec<(Side, FootPose)>,
        Vec<TrajectorySample>,
        Vec<ExecutedSample>,
    ) {
        let mut feet = vec![];
        for i in 0..6 {
            let side = if i % 2 == 0 { Side::Left } else { Side::Right };
            let y = if side == Side::Left { 0.09 } else { -0.09 };
            let yaw = if i >= 4 { 0.2 } else { 0.0 };
            let position = Vec3::new(0.125 * f64::from(i), y, 0.0);
            feet.push((side, FootPose { position, yaw }));
        }
        let foot = |i: usize| feet.get(i).map(|f| f.1).unwrap_or(feet[0].1);
        let phase = SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Flat,
            transfer: None,
        };
        let mut planned = vec![];
        let mut executed = vec![];
        for k in 0..=400 {
            let t = f64::from(k) * 0.01;
            let sway = 0.07 * (std::f64::consts::PI * t).sin();
            let x = 0.625 * t / 4.0;
            let com = Vec3::new(x, 0.6 * sway, 0.8);
            let dcm = Vec3::new(x + 0.05, sway, 0.8);
            let vrp = Vec3::new(x + 0.08, 1.3 * sway, 0.8);
            planned.push(TrajectorySample {
                time: t,
                com_position: com,
                com_velocity: Vec3::zeros(),
                dcm,
                dcm_velocity: Vec3::zeros(),
                vrp,
                phase,
                footstep_index: 0,
                left_foot: foot(0),
                right_foot: foot(1),
            });
            let wobble = Vec3::new(0.005, 0.01, 0.002) * (7.0 * t).sin();
            executed.push(ExecutedSample {
                time: t,
                com_position: com + wobble,
                dcm: dcm + 2.0 * wobble,
                commanded_vrp: vrp + 3.0 * wobble,
            });
        }
        (feet, planned, executed)
    }

    fn count_near(img: &image::RgbImage, colour: RGBColor, tol: i32) -> usize {
        img.pixels()
            .filter(|p| {
                (i32::from(p[0]) - i32::from(colour.0)).abs() <= tol
                    && (i32::from(p[1]) - i32::from(colour.1)).abs() <= tol
                    && (i32::from(p[2]) - i32::from(colour.2)).abs() <= tol
            })
            .count()
    }

    #[test]
    fn plots_a_synthetic_walk_to_a_readable_png() {
        let dir = temp_dir("plot_ok");
        let path = dir.join("walk.png");
        let (feet, planned, executed) = synthetic_walk();
        let walk = WalkPlot {
            title: "Synthetic walk: 6 footholds, 4 s",
            footprints: &feet,
            foot_length: 0.22,
            foot_width: 0.12,
            planned: &planned,
            executed: Some(&executed),
            feet: &[],
        };
        plot_walk(&path, &walk).expect("plot succeeds");
        let img = image::open(&path).expect("PNG decodes").to_rgb8();
        assert_eq!(img.dimensions(), PLOT_SIZE);
        let total = img.pixels().count();
        let white = count_near(&img, RGBColor(255, 255, 255), 0);
        // Not blank: a good part of the picture is ink, but it is mostly background.
        assert!(
            white < total * 97 / 100,
            "only {} non-white px",
            total - white
        );
        assert!(white > total / 2);
        // Every planned path colour and both outlines were drawn.
        for (name, colour) in [
            ("VRP", VRP),
            ("DCM", DCM),
            ("left foot", LEFT_FOOT),
            ("right foot", RIGHT_FOOT),
        ] {
            assert!(count_near(&img, colour, 10) > 200, "{name} colour missing");
        }
        // Only the picture is left in the directory (the temporary file was renamed).
        let entries: Vec<_> = std::fs::read_dir(&dir).expect("dir").collect();
        assert_eq!(entries.len(), 1);

        // Without a measured walk it draws too.
        let plan_only = WalkPlot {
            executed: None,
            ..walk
        };
        plot_walk(&dir.join("plan_only.png"), &plan_only).expect("plan-only plot succeeds");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_input_writes_nothing_and_keeps_an_existing_file() {
        let dir = temp_dir("plot_bad");
        let path = dir.join("walk.png");
        std::fs::write(&path, b"old").expect("write");
        let (feet, mut planned, _) = synthetic_walk();
        let walk = |planned| WalkPlot {
            title: "bad",
            footprints: &feet,
            foot_length: 0.22,
            foot_width: 0.12,
            planned,
            executed: None,
            feet: &[],
        };
        if let Some(s) = planned.get_mut(7) {
            s.dcm.y = f64::NAN;
        }
        let err = plot_walk(&path, &walk(&planned)).expect_err("NaN refused");
        assert!(
            matches!(
                err,
                PlotError::NonFinite {
                    field: "planned dcm",
                    index: 7
                }
            ),
            "{err:?}"
        );
        assert!(matches!(
            plot_walk(&path, &walk(&[])),
            Err(PlotError::EmptyPlan)
        ));
        let thin = WalkPlot {
            foot_width: 0.0,
            ..walk(&planned[..1])
        };
        assert!(matches!(
            plot_walk(&path, &thin),
            Err(PlotError::InvalidFoot(InvalidValue {
                field: "width",
                rule: crate::core::check::Rule::Positive,
                ..
            }))
        ));
        // A directory that does not exist: drawing fails, nothing appears anywhere.
        let missing = dir.join("no_such_dir").join("walk.png");
        let ok_plan = &planned[..1];
        assert!(plot_walk(&missing, &walk(ok_plan)).is_err());
        assert_eq!(std::fs::read(&path).expect("read"), b"old");
        let entries: Vec<_> = std::fs::read_dir(&dir).expect("dir").collect();
        assert_eq!(entries.len(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
