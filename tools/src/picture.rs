//! A picture of a marker array, for where no RViz runs (the README's `docs/markers.png`):
//! [`plot_markers`] draws the markers themselves, with their own colours and sizes, in a top
//! view (world x–y) above a side view (world x–z), both at one equal scale on all axes, like
//! an orthographic RViz camera looking down and sideways. Only the marker types the node
//! publishes are drawn (`LINE_LIST`, `LINE_STRIP`, `SPHERE`, `ARROW` given by two points).

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::FontStyle;

use crate::fsutil::write_atomically;
use crate::plot::{padded_range, register_fonts, tick, PlotError, FONT};
use crate::ros::markers::{ns, FORCE_SCALE};
use crate::ros::msg::{ColorRGBA, Marker, MarkerArray, Point};

/// Picture size \[px\] (width, height).
pub const PICTURE_SIZE: (u32, u32) = (1600, 1100);

/// Height \[px\] of the title strip and width of the legend column.
const TITLE_HEIGHT: u32 = 56;
const LEGEND_WIDTH: u32 = 250;

/// Draws `array` into a PNG at `path` (about [`PICTURE_SIZE`] pixels) under `title`; renders
/// to a temporary file beside it and renames it into place, so an error leaves nothing behind.
pub fn plot_markers(path: &Path, title: &str, array: &MarkerArray) -> Result<(), PlotError> {
    for (index, m) in array.markers.iter().enumerate() {
        let p = &m.pose.position;
        let finite = m
            .points
            .iter()
            .chain(std::iter::once(p))
            .all(|q| q.x.is_finite() && q.y.is_finite() && q.z.is_finite());
        if !finite {
            return Err(PlotError::NonFinite {
                field: "marker point",
                index,
            });
        }
    }
    register_fonts()?;
    write_atomically(path, |tmp| render(tmp, title, array))
}

fn render(tmp: &Path, title: &str, array: &MarkerArray) -> Result<(), PlotError> {
    let root = BitMapBackend::new(tmp, PICTURE_SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(TITLE_HEIGHT);
    let style = (FONT, 28)
        .into_font()
        .style(FontStyle::Bold)
        .color(&BLACK)
        .pos(Pos::new(HPos::Center, VPos::Center));
    head.draw_text(
        title,
        &style,
        (PICTURE_SIZE.0 as i32 / 2, TITLE_HEIGHT as i32 / 2),
    )?;
    let (views, legend) = body.split_horizontally(PICTURE_SIZE.0 - LEGEND_WIDTH);
    // The x extent is shared; each view gets the height its other axis needs at one scale.
    let points: Vec<Point> = array.markers.iter().flat_map(extent).collect();
    let span = |axis: usize| {
        let (lo, hi) = padded_range(points.iter().map(|p| coordinate(p, axis)), 0.4);
        hi - lo
    };
    let height = PICTURE_SIZE.1 - TITLE_HEIGHT;
    let (y_span, z_span) = (span(1), span(2));
    let top_height = (f64::from(height) * y_span / (y_span + z_span)).round() as u32;
    let (top, side) = views.split_vertically(top_height.clamp(height / 4, 3 * height / 4));
    let top = top.titled("Top view (looking down)", (FONT, 22))?;
    let side = side.titled("Side view (looking along +y)", (FONT, 22))?;
    let scale = metres_per_px_for(&top, &side, &points)?;
    draw_view(&top, &points, array, [0, 1], ("x [m]", "y [m]"), scale)?;
    draw_view(&side, &points, array, [0, 2], ("x [m]", "z [m]"), scale)?;
    draw_legend(&legend, array)?;
    root.present()?;
    Ok(())
}

fn rgb(c: &ColorRGBA) -> RGBColor {
    let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    RGBColor(byte(c.r), byte(c.g), byte(c.b))
}

fn coordinate(p: &Point, axis: usize) -> f64 {
    match axis {
        0 => p.x,
        1 => p.y,
        _ => p.z,
    }
}

/// Every point a marker occupies (its vertices, or its position).
fn extent(m: &Marker) -> Vec<Point> {
    if m.points.is_empty() {
        vec![m.pose.position]
    } else {
        m.points.clone()
    }
}

/// Draw order: outlines and paths first, then the arrows, the VRP on top.
fn layer(m: &Marker) -> u8 {
    match m.r#type {
        Marker::LINE_LIST | Marker::LINE_STRIP => 0,
        Marker::ARROW => 1,
        _ => 2,
    }
}

type Area<'b> = DrawingArea<BitMapBackend<'b>, Shift>;

/// The chart of a view on `area` over the ranges `a` (horizontal) and `b` (vertical).
fn chart_on<'a, 'b>(
    area: &'a Area<'b>,
    a: (f64, f64),
    b: (f64, f64),
) -> Result<Chart<'a, 'b>, PlotError> {
    Ok(ChartBuilder::on(area)
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(a.0..a.1, b.0..b.1)?)
}

/// The padded range of coordinate `axis` of `points`.
fn range(points: &[Point], axis: usize) -> (f64, f64) {
    padded_range(points.iter().map(|p| coordinate(p, axis)), 0.4)
}

/// The one scale \[m/px\] at which both views (x–y on `top`, x–z on `side`) show every point.
fn metres_per_px_for<'b>(
    top: &Area<'b>,
    side: &Area<'b>,
    points: &[Point],
) -> Result<f64, PlotError> {
    let mut scale: f64 = 0.0;
    for (area, axis) in [(top, 1), (side, 2)] {
        let (a, b) = (range(points, 0), range(points, axis));
        let (w, h) = chart_on(area, a, b)?.plotting_area().dim_in_pixel();
        let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
        scale = scale.max((a.1 - a.0) / w).max((b.1 - b.0) / h);
    }
    Ok(scale)
}

/// One orthographic view on `area` (already titled): the `axes` (0 = x, 1 = y, 2 = z) of the
/// markers at `metres_per_px`, centred on `points`.
fn draw_view(
    area: &Area<'_>,
    points: &[Point],
    array: &MarkerArray,
    axes: [usize; 2],
    descriptions: (&str, &str),
    metres_per_px: f64,
) -> Result<(), PlotError> {
    let (a, b) = (range(points, axes[0]), range(points, axes[1]));
    let (w, h) = chart_on(area, a, b)?.plotting_area().dim_in_pixel();
    let (w, h) = (f64::from(w.max(1)), f64::from(h.max(1)));
    let (ca, cb) = (0.5 * (a.0 + a.1), 0.5 * (b.0 + b.1));
    let a = (ca - 0.5 * metres_per_px * w, ca + 0.5 * metres_per_px * w);
    let b = (cb - 0.5 * metres_per_px * h, cb + 0.5 * metres_per_px * h);
    let mut chart = chart_on(area, a, b)?;
    chart
        .configure_mesh()
        .x_desc(descriptions.0)
        .y_desc(descriptions.1)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(WHITE.mix(0.0))
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()?;

    let px = |metres: f64| ((metres / metres_per_px).round() as u32).max(1);
    let project = |p: &Point| (coordinate(p, axes[0]), coordinate(p, axes[1]));
    let mut ordered: Vec<&Marker> = array.markers.iter().collect();
    ordered.sort_by_key(|m| layer(m));
    for m in ordered {
        let colour = rgb(&m.color);
        match m.r#type {
            Marker::LINE_LIST => {
                let style = colour.stroke_width(px(m.scale.x));
                chart.draw_series(m.points.chunks_exact(2).map(|pair| {
                    PathElement::new(vec![project(&pair[0]), project(&pair[1])], style)
                }))?;
            }
            Marker::LINE_STRIP => {
                let line: Vec<(f64, f64)> = m.points.iter().map(project).collect();
                chart.draw_series(std::iter::once(PathElement::new(
                    line,
                    colour.stroke_width(px(m.scale.x)),
                )))?;
            }
            Marker::SPHERE => {
                let radius = px(0.5 * m.scale.x) as i32;
                let centre = project(&m.pose.position);
                chart.draw_series([
                    Circle::new(centre, radius, colour.filled()),
                    Circle::new(centre, radius, BLACK.stroke_width(1)),
                ])?;
            }
            Marker::ARROW if m.points.len() == 2 => {
                draw_arrow(&mut chart, m, colour, metres_per_px, &project)?;
            }
            _ => {}
        }
    }
    Ok(())
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// An arrow from `points[0]` to `points[1]` as RViz draws it (shaft diameter `scale.x`, head
/// diameter `scale.y`, head length `scale.z`), projected. Seen along its axis (shorter on
/// the picture than its head) it shows as its head's disc.
fn draw_arrow(
    chart: &mut Chart<'_, '_>,
    m: &Marker,
    colour: RGBColor,
    metres_per_px: f64,
    project: &dyn Fn(&Point) -> (f64, f64),
) -> Result<(), PlotError> {
    let (start, end) = (project(&m.points[0]), project(&m.points[1]));
    let (dx, dy) = (end.0 - start.0, end.1 - start.1);
    let length = dx.hypot(dy);
    let full = (m.points[1].to_vec3() - m.points[0].to_vec3()).norm();
    if full == 0.0 {
        return Ok(());
    }
    let head = m.scale.z.min(full) * length / full;
    let half_width = 0.5 * m.scale.y;
    if length <= head.max(2.0 * metres_per_px) {
        let radius = ((half_width / metres_per_px).round() as i32).max(2);
        chart.draw_series([
            Circle::new(end, radius, colour.mix(0.6).filled()),
            Circle::new(end, radius, colour.stroke_width(2)),
        ])?;
        return Ok(());
    }
    let (ux, uy) = (dx / length, dy / length);
    let base = (end.0 - ux * head, end.1 - uy * head);
    let shaft = ((m.scale.x / metres_per_px).round() as u32).max(1);
    chart.draw_series(std::iter::once(PathElement::new(
        vec![start, base],
        colour.stroke_width(shaft),
    )))?;
    let (nx, ny) = (-uy * half_width, ux * half_width);
    chart.draw_series(std::iter::once(Polygon::new(
        vec![end, (base.0 + nx, base.1 + ny), (base.0 - nx, base.1 - ny)],
        colour.filled(),
    )))?;
    Ok(())
}

/// Readable name of a marker of the node's layout, `ns/id` otherwise.
fn label(m: &Marker) -> String {
    let side = if m.id == 0 { "left" } else { "right" };
    match m.ns.as_str() {
        ns::FOOTHOLDS => format!("footholds ({side} soles)"),
        ns::SUPPORT_POLYGON => "support polygon".to_owned(),
        ns::DCM_PATH => "DCM path ahead".to_owned(),
        ns::COM_PATH => "CoM path ahead".to_owned(),
        ns::VRP => "commanded VRP".to_owned(),
        ns::CONTACT_FORCE => format!("{side} foot force"),
        ns::SWING_PATH => format!("{side} sole path ahead"),
        other => format!("{other}/{}", m.id),
    }
}

fn draw_legend(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    array: &MarkerArray,
) -> Result<(), PlotError> {
    let text = (FONT, 17).into_font().color(&BLACK);
    let left = text.pos(Pos::new(HPos::Left, VPos::Center));
    let mut y = 70;
    for m in &array.markers {
        let colour = rgb(&m.color);
        match m.r#type {
            Marker::SPHERE => area.draw(&Circle::new((24, y), 8, colour.filled()))?,
            Marker::ARROW => {
                area.draw(&PathElement::new([(8, y), (30, y)], colour.stroke_width(4)))?;
                area.draw(&Polygon::new(
                    vec![(40, y), (30, y - 7), (30, y + 7)],
                    colour.filled(),
                ))?;
            }
            _ => area.draw(&PathElement::new([(8, y), (40, y)], colour.stroke_width(3)))?,
        }
        area.draw_text(&label(m), &left, (50, y))?;
        y += 30;
    }
    y += 10;
    for line in [
        format!("arrows: {:.0} mm per N,", FORCE_SCALE * 1e3),
        "from the foot's CoP".to_owned(),
        format!(
            "frame: {}",
            array
                .markers
                .first()
                .map_or("", |m| m.header.frame_id.as_str())
        ),
    ] {
        area.draw_text(&line, &left, (8, y))?;
        y += 24;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_points_are_refused_and_nothing_is_written() {
        let dir = std::env::temp_dir().join(format!("dcm_markers_pic_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.png");
        let array = MarkerArray {
            markers: vec![Marker {
                r#type: Marker::LINE_STRIP,
                points: vec![
                    Point::default(),
                    Point {
                        x: f64::NAN,
                        y: 0.0,
                        z: 0.0,
                    },
                ],
                ..Marker::default()
            }],
        };
        assert!(matches!(
            plot_markers(&path, "bad", &array),
            Err(PlotError::NonFinite { index: 0, .. })
        ));
        assert!(!path.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
