//! RViz markers of the walk (`/dcm/markers`, `visualization_msgs/MarkerArray`): a pure
//! builder, [`markers`], from a controller [`Setpoint`] and a [`PlanPreview`] of the plan being
//! walked.
//!
//! # What is drawn
//!
//! Every array holds the same ten markers, in this order, so that RViz replaces each one in
//! place (stable `ns`/`id`, `action` ADD, `lifetime` 0 = forever, `frame_locked` false, identity
//! pose unless said otherwise, every point in the node's world frame):
//!
//! | `ns` | `id` | type | what |
//! | --- | --- | --- | --- |
//! | `footholds` | 0 / 1 | `LINE_LIST` | outlines of the left / right sole rectangles of every foothold of the plan (4 segments, 8 points each); standing: the two feet |
//! | `support_polygon` | 0 | `LINE_STRIP` | the support polygon of the desired phase (loaded feet only), closed (first vertex repeated), on the ground plane |
//! | `dcm_path` | 0 | `LINE_STRIP` | the planned DCM from now to [`PATH_HORIZON`] ahead, sampled every [`PREVIEW_STEP`] |
//! | `com_path` | 0 | `LINE_STRIP` | the planned CoM, same span |
//! | `vrp` | 0 | `SPHERE` | the commanded VRP (2.17a), at `pose.position` |
//! | `contact_force` | 0 / 1 | `ARROW` | the force the ground applies to the left / right foot, from its CoP to CoP + F · [`FORCE_SCALE`] (1 mm per newton); zero length for an unloaded foot |
//! | `swing_path` | 0 / 1 | `LINE_STRIP` | the left / right sole centre from now to [`PATH_HORIZON`] ahead (its swings, docs/theory.md §2.6), same sampling |
//!
//! A path has at least two points (the current desired point twice while standing). The
//! support polygon of no loaded foot has no point.
//!
//! # Where the preview comes from
//!
//! The node's receiving thread makes a [`PlanPreview`] of every plan it prepares
//! ([`PlanPreview::of_prepared`]: allocation is fine there) and hands it to the publishing
//! thread through a ring, ahead of the plan itself. The publishing thread keeps them in a
//! [`PreviewSelector`], adopts the one of the plan the loop accepted, and otherwise draws a
//! [`PlanPreview::standing`] of the current stance. The control loop is not involved.
//!
//! The CoM preview is the plan's trajectory; the controller adds a correction decaying with
//! e^(−ωt) when a walk starts while the CoM still converges from the previous one, so the
//! first few hundred milliseconds of `com_path` may differ from `/dcm/com` by that much.

use std::collections::VecDeque;

use crate::core::contact::{FootGeometry, SupportPolygon};
use crate::core::controller::{ControllerState, PreparedPlan, Setpoint};
use crate::core::planner::Trajectory;
use crate::core::swing::{SwingParams, SwingPlan};
use crate::core::types::{Feet, FootPose, Side, TrajectorySample, Vec3};

use super::msg::{
    ColorRGBA, Duration, Header, Marker, MarkerArray, Point, Pose, Quaternion, Time, Vector3,
};

/// Rate at which the node publishes markers \[Hz\] (every `rate / MARKER_RATE_HZ`-th setpoint,
/// [`marker_period`]).
pub const MARKER_RATE_HZ: f64 = 10.0;

/// Time step of the DCM and CoM paths of a [`PlanPreview`] \[s\].
pub const PREVIEW_STEP: f64 = 0.02;

/// How far ahead the DCM and CoM paths reach \[s\].
pub const PATH_HORIZON: f64 = 1.5;

/// Length of a force arrow per newton \[m/N\]: 1 mm/N (a 600 N foot force is 0.6 m long).
pub const FORCE_SCALE: f64 = 1e-3;

/// Most path samples a [`PlanPreview`] holds (2000 s of plan at [`PREVIEW_STEP`], 5.6 MB);
/// a longer plan is sampled proportionally more coarsely.
pub const MAX_PREVIEW_SAMPLES: usize = 100_000;

/// Most footholds drawn (a window around the current one: a quarter behind, the rest ahead),
/// which bounds a marker array to about 40 kB.
pub const MAX_FOOTHOLDS_DRAWN: usize = 200;

/// Marker namespaces.
pub mod ns {
    /// Sole outlines of the footholds (`LINE_LIST`, id 0 left, 1 right).
    pub const FOOTHOLDS: &str = "footholds";
    /// Support polygon of the desired phase (`LINE_STRIP`).
    pub const SUPPORT_POLYGON: &str = "support_polygon";
    /// Planned DCM ahead (`LINE_STRIP`).
    pub const DCM_PATH: &str = "dcm_path";
    /// Planned CoM ahead (`LINE_STRIP`).
    pub const COM_PATH: &str = "com_path";
    /// Commanded VRP (`SPHERE`).
    pub const VRP: &str = "vrp";
    /// Per-foot contact forces (`ARROW`, id 0 left, 1 right).
    pub const CONTACT_FORCE: &str = "contact_force";
    /// The soles' paths ahead (ids 0 / 1: left / right).
    pub const SWING_PATH: &str = "swing_path";
}

/// Id of a per-foot marker: 0 for the left foot, 1 for the right.
pub fn foot_id(side: Side) -> i32 {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// The markers of every array, in order: namespace, id, type.
pub const LAYOUT: [(&str, i32, i32); 10] = [
    (ns::FOOTHOLDS, 0, Marker::LINE_LIST),
    (ns::FOOTHOLDS, 1, Marker::LINE_LIST),
    (ns::SUPPORT_POLYGON, 0, Marker::LINE_STRIP),
    (ns::DCM_PATH, 0, Marker::LINE_STRIP),
    (ns::COM_PATH, 0, Marker::LINE_STRIP),
    (ns::VRP, 0, Marker::SPHERE),
    (ns::CONTACT_FORCE, 0, Marker::ARROW),
    (ns::CONTACT_FORCE, 1, Marker::ARROW),
    (ns::SWING_PATH, 0, Marker::LINE_STRIP),
    (ns::SWING_PATH, 1, Marker::LINE_STRIP),
];

/// Number of markers in every array.
pub const MARKER_COUNT: usize = LAYOUT.len();

/// Colours (sRGB, opaque unless said), those of the tools' `plot` module where it has one.
pub mod colors {
    use crate::ros::msg::ColorRGBA;

    const fn rgb(r: u8, g: u8, b: u8, a: f32) -> ColorRGBA {
        ColorRGBA {
            r: r as f32 / 255.0,
            g: g as f32 / 255.0,
            b: b as f32 / 255.0,
            a,
        }
    }

    /// Left soles and the left force arrow (blue).
    pub const LEFT_FOOT: ColorRGBA = rgb(31, 119, 180, 1.0);
    /// Right soles and the right force arrow (red).
    pub const RIGHT_FOOT: ColorRGBA = rgb(214, 39, 40, 1.0);
    /// Support polygon (green).
    pub const SUPPORT_POLYGON: ColorRGBA = rgb(44, 160, 44, 1.0);
    /// DCM path (orange).
    pub const DCM: ColorRGBA = rgb(255, 127, 14, 1.0);
    /// CoM path (purple).
    pub const COM: ColorRGBA = rgb(148, 103, 189, 1.0);
    /// Commanded VRP (cyan).
    pub const VRP: ColorRGBA = rgb(23, 190, 207, 1.0);
}

/// Line width of the sole outlines \[m\].
pub const FOOTHOLD_LINE_WIDTH: f64 = 0.006;
/// Line width of the support polygon \[m\].
pub const POLYGON_LINE_WIDTH: f64 = 0.01;
/// Line width of the DCM and CoM paths \[m\].
pub const PATH_LINE_WIDTH: f64 = 0.012;
/// Diameter of the VRP sphere \[m\].
pub const VRP_DIAMETER: f64 = 0.04;
/// Force arrows: shaft diameter, head diameter, head length \[m\] (the `scale` of an arrow
/// given by two points).
pub const ARROW_SCALE: Vector3 = Vector3 {
    x: 0.015,
    y: 0.035,
    z: 0.05,
};

/// One sample of the DCM and CoM paths of a plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSample {
    /// Plan time \[s\].
    pub time: f64,
    /// Desired DCM ξ_d \[m\].
    pub dcm: Vec3,
    /// Desired CoM x_d \[m\].
    pub com: Vec3,
    /// Each sole centre \[m\] (on its foothold, or on its swing).
    pub feet: Feet<Vec3>,
}

/// What the markers show of a plan: its footholds and its DCM and CoM paths, sampled every
/// [`PREVIEW_STEP`] from plan time 0 to the end of the trajectory. Made off the control loop.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanPreview {
    /// The plan's id (the id of the setpoints while it is walked).
    pub plan_id: u32,
    /// Footholds in plan order (standing: the two feet).
    pub footholds: Vec<(Side, FootPose)>,
    /// DCM and CoM in time order (standing: none).
    pub path: Vec<PathSample>,
    /// Δz_vrp \[m\]: the ground is the VRP height minus this.
    pub vrp_height: f64,
}

impl PlanPreview {
    /// The preview of `trajectory`, walked as plan `plan_id`, its feet swinging as the node's
    /// defaults plan them ([`SwingParams::default`], soles of the example biped; none if they
    /// refuse the plan).
    pub fn of_trajectory(plan_id: u32, trajectory: &Trajectory) -> PlanPreview {
        let mut swings = SwingPlan::default();
        let foot = FootGeometry {
            length: 0.22,
            width: 0.12,
        };
        let _ = swings.rebuild(trajectory, &SwingParams::default(), &foot);
        PlanPreview::of_parts(plan_id, trajectory, &swings)
    }

    /// The preview of `trajectory` with the feet of `swings`.
    fn of_parts(plan_id: u32, trajectory: &Trajectory, swings: &SwingPlan) -> PlanPreview {
        let duration = trajectory.duration().max(0.0);
        // Whole steps, and the end itself; coarser beyond MAX_PREVIEW_SAMPLES.
        let limit = (MAX_PREVIEW_SAMPLES - 1) as f64;
        let step = PREVIEW_STEP.max(duration / limit);
        let steps = ((duration / step).ceil() as usize).min(MAX_PREVIEW_SAMPLES - 1);
        let path = (0..=steps)
            .map(|k| {
                let t = (k as f64 * step).min(duration);
                let s = trajectory.sample(t);
                PathSample {
                    time: t,
                    dcm: s.dcm,
                    com: s.com_position,
                    feet: swings.sample(t, &s.feet()).map(|m| m.position),
                }
            })
            .collect();
        PlanPreview {
            plan_id,
            footholds: trajectory
                .footsteps()
                .iter()
                .map(|f| (f.side, f.pose()))
                .collect(),
            path,
            vrp_height: trajectory.vrp_height(),
        }
    }

    /// The preview of a prepared plan (before [`crate::core::controller::Controller::accept`]:
    /// after it, the plan holds the trajectory it replaced).
    pub fn of_prepared(plan: &PreparedPlan) -> PlanPreview {
        PlanPreview::of_parts(plan.plan_id(), plan.trajectory(), plan.walk().swings())
    }

    /// The preview while standing in `desired` (its two feet, no path), for plan `plan_id`.
    pub fn standing(plan_id: u32, desired: &TrajectorySample, vrp_height: f64) -> PlanPreview {
        PlanPreview {
            plan_id,
            footholds: vec![
                (Side::Left, desired.left_foot),
                (Side::Right, desired.right_foot),
            ],
            path: Vec::new(),
            vrp_height,
        }
    }

    /// The path samples after plan time `from` up to `from + horizon` \[s\].
    pub fn ahead(&self, from: f64, horizon: f64) -> &[PathSample] {
        let first = self.path.partition_point(|s| s.time <= from);
        let end = self.path.partition_point(|s| s.time <= from + horizon);
        self.path.get(first..end.max(first)).unwrap_or(&[])
    }
}

/// Markers published every `marker_period(rate)`-th setpoint: about [`MARKER_RATE_HZ`] at a
/// loop rate of `rate` \[Hz\] (100 at 1 kHz), at least 1.
pub fn marker_period(rate: f64) -> u64 {
    let period = (rate / MARKER_RATE_HZ).round();
    if period.is_finite() && period >= 1.0 {
        period as u64
    } else {
        1
    }
}

/// The marker array of `setpoint` stamped `stamp` in `frame`, drawing `preview` (the plan
/// walked, or a standing preview) with soles of `foot`. The paths are drawn only while
/// `setpoint` walks the plan of `preview`.
pub fn markers(
    setpoint: &Setpoint,
    preview: &PlanPreview,
    frame: &str,
    stamp: Time,
    foot: &FootGeometry,
) -> MarkerArray {
    let d = &setpoint.desired;
    let style = Style { frame, stamp };
    let walking = setpoint.state == ControllerState::Walking && setpoint.plan_id == preview.plan_id;
    let shown = foothold_window(preview.footholds.len(), walking.then_some(d.footstep_index));
    let ahead = if walking {
        preview.ahead(d.time, PATH_HORIZON)
    } else {
        &[]
    };
    let markers = vec![
        style.line(
            LAYOUT[0],
            colors::LEFT_FOOT,
            FOOTHOLD_LINE_WIDTH,
            sole_outlines(preview, shown.clone(), foot, Side::Left),
        ),
        style.line(
            LAYOUT[1],
            colors::RIGHT_FOOT,
            FOOTHOLD_LINE_WIDTH,
            sole_outlines(preview, shown, foot, Side::Right),
        ),
        style.line(
            LAYOUT[2],
            colors::SUPPORT_POLYGON,
            POLYGON_LINE_WIDTH,
            support_polygon(d, foot, preview.vrp_height),
        ),
        style.line(
            LAYOUT[3],
            colors::DCM,
            PATH_LINE_WIDTH,
            path_points(d.dcm, ahead, |s| s.dcm),
        ),
        style.line(
            LAYOUT[4],
            colors::COM,
            PATH_LINE_WIDTH,
            path_points(d.com_position, ahead, |s| s.com),
        ),
        style.sphere(LAYOUT[5], colors::VRP, setpoint.command.vrp, VRP_DIAMETER),
        style.force_arrow(setpoint, Side::Left, colors::LEFT_FOOT),
        style.force_arrow(setpoint, Side::Right, colors::RIGHT_FOOT),
        style.line(
            LAYOUT[8],
            colors::LEFT_FOOT,
            FOOTHOLD_LINE_WIDTH,
            path_points(setpoint.feet.left.position, ahead, |s| s.feet.left),
        ),
        style.line(
            LAYOUT[9],
            colors::RIGHT_FOOT,
            FOOTHOLD_LINE_WIDTH,
            path_points(setpoint.feet.right.position, ahead, |s| s.feet.right),
        ),
    ];
    debug_assert_eq!(markers.len(), MARKER_COUNT);
    MarkerArray { markers }
}

/// What every marker of one array shares: its frame and stamp.
struct Style<'a> {
    frame: &'a str,
    stamp: Time,
}

impl Style<'_> {
    /// A marker of `slot` (namespace, id, type) in `color`: ADD, lifetime 0, identity pose.
    fn base(&self, (ns, id, kind): (&str, i32, i32), color: ColorRGBA) -> Marker {
        Marker {
            header: Header {
                stamp: self.stamp,
                frame_id: self.frame.to_owned(),
            },
            ns: ns.to_owned(),
            id,
            r#type: kind,
            action: Marker::ADD,
            pose: Pose::default(),
            color,
            lifetime: Duration::default(),
            frame_locked: false,
            ..Marker::default()
        }
    }

    /// A line list or strip through `points` \[m\], `width` \[m\] wide.
    fn line(
        &self,
        slot: (&str, i32, i32),
        color: ColorRGBA,
        width: f64,
        points: Vec<Point>,
    ) -> Marker {
        Marker {
            scale: Vector3 {
                x: width,
                y: 0.0,
                z: 0.0,
            },
            points,
            ..self.base(slot, color)
        }
    }

    /// A sphere of `diameter` \[m\] centred on `centre` \[m\].
    fn sphere(
        &self,
        slot: (&str, i32, i32),
        color: ColorRGBA,
        centre: Vec3,
        diameter: f64,
    ) -> Marker {
        Marker {
            pose: Pose {
                position: centre.into(),
                orientation: Quaternion::default(),
            },
            scale: Vector3 {
                x: diameter,
                y: diameter,
                z: diameter,
            },
            ..self.base(slot, color)
        }
    }

    /// The arrow of the force the ground applies to the `side` foot: from its CoP to
    /// CoP + F · [`FORCE_SCALE`]; zero length when the foot is unloaded.
    fn force_arrow(&self, setpoint: &Setpoint, side: Side, color: ColorRGBA) -> Marker {
        let result = setpoint.distribution.foot(side);
        let start = result.cop;
        let end = if result.active {
            start + result.world.force * FORCE_SCALE
        } else {
            start
        };
        Marker {
            scale: ARROW_SCALE,
            points: vec![start.into(), end.into()],
            ..self.base(LAYOUT[6 + foot_id(side) as usize], color)
        }
    }
}

/// The outlines (4 segments, 8 points each) of the `side` soles among the footholds `shown`
/// of `preview`.
fn sole_outlines(
    preview: &PlanPreview,
    shown: std::ops::Range<usize>,
    foot: &FootGeometry,
    side: Side,
) -> Vec<Point> {
    preview
        .footholds
        .get(shown)
        .unwrap_or(&[])
        .iter()
        .filter(|(s, _)| *s == side)
        .flat_map(|(_, pose)| {
            let c = foot.corners(pose);
            (0..4).flat_map(move |i| [c[i].into(), c[(i + 1) % 4].into()])
        })
        .collect()
}

/// A path from the desired point `now` \[m\] through the `get` point of every sample `ahead`;
/// at least two points (`now` twice when nothing is ahead).
fn path_points(now: Vec3, ahead: &[PathSample], get: fn(&PathSample) -> Vec3) -> Vec<Point> {
    let mut points: Vec<Point> = std::iter::once(now)
        .chain(ahead.iter().map(get))
        .map(Point::from)
        .collect();
    if points.len() < 2 {
        points.push(now.into());
    }
    points
}

/// The footholds drawn of `len`: all up to [`MAX_FOOTHOLDS_DRAWN`], else a window of that
/// many around `current` (a quarter behind it), or the first ones.
fn foothold_window(len: usize, current: Option<usize>) -> std::ops::Range<usize> {
    if len <= MAX_FOOTHOLDS_DRAWN {
        return 0..len;
    }
    let start = current
        .unwrap_or(0)
        .saturating_sub(MAX_FOOTHOLDS_DRAWN / 4)
        .min(len - MAX_FOOTHOLDS_DRAWN);
    start..start + MAX_FOOTHOLDS_DRAWN
}

/// The support polygon of the loaded feet of `desired`, closed, on the ground plane (the
/// planned VRP height minus `vrp_height`), as the controller's guard computes it.
fn support_polygon(desired: &TrajectorySample, foot: &FootGeometry, vrp_height: f64) -> Vec<Point> {
    let ground = desired.vrp.z - vrp_height;
    let polygon = SupportPolygon::of_contacts(
        &desired.phase,
        &desired.feet(),
        &Feet::splat(*foot),
        &desired.com_position,
        ground,
    )
    .unwrap_or(SupportPolygon::EMPTY);
    let mut points: Vec<Point> = (0..polygon.len())
        .filter_map(|i| polygon.vertex(i))
        .map(Point::from)
        .collect();
    if let Some(first) = points.first().copied() {
        points.push(first);
    }
    points
}

/// Most previews a [`PreviewSelector`] keeps waiting for their plan's answer (more than the
/// plans that can be in flight to the loop).
pub const MAX_PENDING_PREVIEWS: usize = 16;

/// The publishing thread's choice of preview: previews of prepared plans wait (in the order
/// the plans were handed to the loop) until the loop accepts or refuses their plan.
#[derive(Debug, Default)]
pub struct PreviewSelector {
    pending: VecDeque<Box<PlanPreview>>,
    walking: Option<Box<PlanPreview>>,
}

impl PreviewSelector {
    /// A preview of a plan handed to the loop (the oldest is dropped beyond
    /// [`MAX_PENDING_PREVIEWS`]).
    pub fn offer(&mut self, preview: Box<PlanPreview>) {
        if self.pending.len() == MAX_PENDING_PREVIEWS {
            self.pending.pop_front();
        }
        self.pending.push_back(preview);
    }

    /// The loop accepted plan `plan_id`: its (oldest pending) preview becomes the walked one;
    /// the previews offered before it belong to plans that will never start.
    pub fn accepted(&mut self, plan_id: u32) {
        if let Some(i) = self.pending.iter().position(|p| p.plan_id == plan_id) {
            self.pending.drain(..i);
            self.walking = self.pending.pop_front();
        }
    }

    /// The loop refused plan `plan_id`: its (oldest pending) preview is dropped.
    pub fn refused(&mut self, plan_id: u32) {
        if let Some(i) = self.pending.iter().position(|p| p.plan_id == plan_id) {
            self.pending.remove(i);
        }
    }

    /// The preview of the plan `setpoint` walks, if known (a pending one of that id is
    /// adopted, in case the setpoint comes before the loop's `Accepted` event); `None` while
    /// standing.
    pub fn for_setpoint(&mut self, setpoint: &Setpoint) -> Option<&PlanPreview> {
        if setpoint.state != ControllerState::Walking {
            return None;
        }
        if self.walking.as_ref().map(|p| p.plan_id) != Some(setpoint.plan_id) {
            self.accepted(setpoint.plan_id);
        }
        self.walking
            .as_deref()
            .filter(|p| p.plan_id == setpoint.plan_id)
    }

    /// Previews waiting for an answer.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::controller::{ComEstimate, Controller, ControllerConfig, PlanBuilder};
    use crate::core::plan::Plan;
    use crate::core::types::FootContact;

    const PLAN: &str = "
support: double
start: rest
ending: between_feet
vrp_height: 0.8
double_support_duration: 0.2
double_support_ratio: 0.5
initial_com: [0.0, 0.0, 0.8]
footsteps:
  - {side: left,  position: [0.0,  0.1, 0.0], yaw: 0.0, duration: 0.8}
  - {side: right, position: [0.0, -0.1, 0.0], yaw: 0.0, duration: 0.7}
  - {side: left,  position: [0.25, 0.1, 0.0], yaw: 0.0, duration: 0.7}
  - {side: right, position: [0.5, -0.1, 0.0], yaw: 0.2, duration: 0.7}
  - {side: left,  position: [0.5,  0.1, 0.0], yaw: 0.2, duration: 0.8}
";

    /// A controller that stands (one perfect estimate), its config, and a prepared plan.
    fn standing_controller() -> (Controller, ControllerConfig) {
        let config = ControllerConfig::default();
        let mut c = Controller::new(config.clone()).unwrap();
        let d = c.setpoint().desired;
        tick_on_plan(&mut c, 0.0, &d);
        (c, config)
    }

    fn tick_on_plan(c: &mut Controller, now: f64, d: &TrajectorySample) -> Setpoint {
        let e = ComEstimate {
            time: now,
            com_position: d.com_position,
            com_velocity: d.com_velocity,
        };
        *c.tick(now, Some(&e))
    }

    /// Walks `PLAN` with perfect estimates at 1 kHz up to controller time `until` \[s\];
    /// returns the preview and the last setpoint.
    fn walk_until(until: f64) -> (PlanPreview, Setpoint, ControllerConfig) {
        let (mut c, config) = standing_controller();
        let plan = Plan::from_yaml_str(PLAN).unwrap();
        let mut builder = PlanBuilder::new(&config).unwrap();
        let mut prepared = builder
            .prepare(&plan, 7, &c.plan_reference().unwrap(), 0.0)
            .unwrap();
        let preview = PlanPreview::of_prepared(&prepared);
        c.accept(&mut prepared, 0.001).unwrap();
        let mut s = *c.setpoint();
        let mut k = 1;
        while f64::from(k) * 1e-3 <= until {
            let now = f64::from(k) * 1e-3;
            let d = s.desired;
            s = tick_on_plan(&mut c, now, &d);
            k += 1;
        }
        (preview, s, config)
    }

    fn find<'a>(array: &'a MarkerArray, ns: &str, id: i32) -> &'a Marker {
        array
            .markers
            .iter()
            .find(|m| m.ns == ns && m.id == id)
            .unwrap_or_else(|| panic!("no marker {ns}/{id}"))
    }

    fn v(p: &Point) -> Vec3 {
        p.to_vec3()
    }

    #[test]
    fn every_array_has_the_same_markers_with_stable_ids() {
        let (preview, s, config) = walk_until(1.3);
        let stamp = Time {
            sec: 1_700_000_000,
            nanosec: 5,
        };
        let a = markers(&s, &preview, "odom", stamp, &config.foot);
        let standing = PlanPreview::standing(0, &s.desired, config.vrp_height);
        let b = markers(&s, &standing, "odom", stamp, &config.foot);
        for array in [&a, &b] {
            assert_eq!(array.markers.len(), MARKER_COUNT);
            let layout: Vec<(&str, i32, i32)> = array
                .markers
                .iter()
                .map(|m| (m.ns.as_str(), m.id, m.r#type))
                .collect();
            assert_eq!(layout, LAYOUT);
            for m in &array.markers {
                assert_eq!(m.header.frame_id, "odom");
                assert_eq!(m.header.stamp, stamp);
                assert_eq!(m.action, Marker::ADD);
                assert_eq!(m.lifetime, Duration::default());
                assert!(!m.frame_locked);
                assert!(m.color.a > 0.0, "{} invisible", m.ns);
                assert_eq!(m.pose.orientation, Quaternion::default());
            }
        }
    }

    #[test]
    fn footholds_outline_every_sole_of_the_plan_with_its_side_colour() {
        let (preview, s, config) = walk_until(0.5);
        assert_eq!(preview.footholds.len(), 5);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let left = find(&a, ns::FOOTHOLDS, 0);
        let right = find(&a, ns::FOOTHOLDS, 1);
        assert_eq!(left.points.len(), 3 * 8);
        assert_eq!(right.points.len(), 2 * 8);
        assert_eq!(left.color, colors::LEFT_FOOT);
        assert_eq!(right.color, colors::RIGHT_FOOT);
        assert_eq!(left.scale.x, FOOTHOLD_LINE_WIDTH);
        // The third left foothold (0.5, 0.1) turned by 0.2 rad: its segments join its corners.
        let pose = preview.footholds[4].1;
        let corners = config.foot.corners(&pose);
        for (i, pair) in left.points[16..24].chunks(2).enumerate() {
            assert!((v(&pair[0]) - corners[i]).norm() < 1e-12);
            assert!((v(&pair[1]) - corners[(i + 1) % 4]).norm() < 1e-12);
        }
        // Standing: the two feet only.
        let standing = PlanPreview::standing(7, &s.desired, config.vrp_height);
        let b = markers(&s, &standing, "world", Time::default(), &config.foot);
        assert_eq!(find(&b, ns::FOOTHOLDS, 0).points.len(), 8);
        assert_eq!(find(&b, ns::FOOTHOLDS, 1).points.len(), 8);
    }

    #[test]
    fn arrows_are_the_foot_forces_at_one_millimetre_per_newton() {
        // In a double-support window (both feet loaded) and in single support.
        for t in [0.4, 1.2] {
            let (preview, s, config) = walk_until(t);
            let a = markers(&s, &preview, "world", Time::default(), &config.foot);
            let mut loaded = 0;
            for side in [Side::Left, Side::Right] {
                let m = find(&a, ns::CONTACT_FORCE, foot_id(side));
                let r = s.distribution.foot(side);
                assert_eq!(m.points.len(), 2);
                assert_eq!(m.scale, ARROW_SCALE);
                assert!((v(&m.points[0]) - r.cop).norm() < 1e-12);
                let length = v(&m.points[1]) - v(&m.points[0]);
                if r.active {
                    loaded += 1;
                    assert!(r.world.force.norm() > 10.0);
                    assert!((length - r.world.force * FORCE_SCALE).norm() < 1e-12);
                    assert!(
                        (length.norm() - r.world.force.norm() * 1e-3).abs() < 1e-12,
                        "1 mm/N"
                    );
                } else {
                    assert_eq!(length.norm(), 0.0);
                }
            }
            let phase = s.desired.phase;
            let expected =
                usize::from(phase.left.is_loaded()) + usize::from(phase.right.is_loaded());
            assert_eq!(loaded, expected, "t = {t}: {phase:?}");
            assert_eq!(find(&a, ns::CONTACT_FORCE, 0).color, colors::LEFT_FOOT);
            assert_eq!(find(&a, ns::CONTACT_FORCE, 1).color, colors::RIGHT_FOOT);
        }
        // The whole weight is carried: the arrows add up to m̂ g (standing still, no dynamics).
        let (c, config) = standing_controller();
        let s = *c.setpoint();
        let preview = PlanPreview::standing(0, &s.desired, config.vrp_height);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let total: f64 = [0, 1]
            .iter()
            .map(|&id| {
                let m = find(&a, ns::CONTACT_FORCE, id);
                (v(&m.points[1]) - v(&m.points[0])).z
            })
            .sum();
        let weight = config.mass * crate::core::types::GRAVITY;
        assert!(
            (total - weight * FORCE_SCALE).abs() < 1e-6,
            "{total} vs {weight}"
        );
    }

    #[test]
    fn paths_reach_the_horizon_ahead_and_start_at_the_desired_state() {
        let (preview, s, config) = walk_until(1.0);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let dcm = find(&a, ns::DCM_PATH, 0);
        let com = find(&a, ns::COM_PATH, 0);
        // Now, then one point every 20 ms for 1.5 s.
        let expected = 1 + (PATH_HORIZON / PREVIEW_STEP).round() as usize;
        assert!(
            dcm.points.len().abs_diff(expected) <= 1,
            "{} points",
            dcm.points.len()
        );
        assert_eq!(com.points.len(), dcm.points.len());
        assert_eq!(v(&dcm.points[0]), s.desired.dcm);
        assert_eq!(v(&com.points[0]), s.desired.com_position);
        assert_eq!(dcm.color, colors::DCM);
        assert_eq!(com.color, colors::COM);
        // The path is the trajectory: the last point is the plan 1.5 s later.
        let t = s.desired.time;
        let last = preview.ahead(t, PATH_HORIZON).last().unwrap();
        assert!(last.time > t + PATH_HORIZON - PREVIEW_STEP && last.time <= t + PATH_HORIZON);
        assert_eq!(v(dcm.points.last().unwrap()), last.dcm);
        // Near the end, the path stops at the end of the plan.
        let end_time = preview.path.last().unwrap().time;
        let (preview, s, _) = walk_until(end_time - 0.5);
        assert_eq!(s.state, ControllerState::Walking);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let end = preview.path.last().unwrap();
        assert!(s.desired.time + PATH_HORIZON > end.time);
        assert_eq!(v(find(&a, ns::DCM_PATH, 0).points.last().unwrap()), end.dcm);
        // A preview of another plan (or none: standing) draws no path, only the point now.
        let other = PlanPreview {
            plan_id: 8,
            ..preview.clone()
        };
        let b = markers(&s, &other, "world", Time::default(), &config.foot);
        let p = &find(&b, ns::DCM_PATH, 0).points;
        assert_eq!(p.len(), 2);
        assert_eq!((v(&p[0]), v(&p[1])), (s.desired.dcm, s.desired.dcm));
    }

    #[test]
    fn the_sole_paths_ahead_start_at_the_feet_and_follow_their_swings() {
        // At 1.0 s the left foot swings (single support on footsteps[1] after PLAN's 0.8 s
        // transfer); the right foot's swing follows within the horizon.
        let (preview, s, config) = walk_until(1.0);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        for (side, colour) in [
            (Side::Left, colors::LEFT_FOOT),
            (Side::Right, colors::RIGHT_FOOT),
        ] {
            let path = find(&a, ns::SWING_PATH, foot_id(side));
            assert_eq!(path.color, colour);
            assert_eq!(v(&path.points[0]), s.feet[side].position);
            let top = path.points.iter().map(|p| p.z).fold(0.0, f64::max);
            // Each foot swings within the 1.5 s ahead; never above swing_height.
            assert!(top > 0.04 && top <= 0.05 + 1e-9, "{side:?}: {top}");
        }
    }

    #[test]
    fn the_preview_samples_the_whole_trajectory_every_20_ms() {
        let plan = Plan::from_yaml_str(PLAN).unwrap();
        let trajectory = Trajectory::new(&plan).unwrap();
        let p = PlanPreview::of_trajectory(3, &trajectory);
        assert_eq!(p.plan_id, 3);
        assert_eq!(p.vrp_height, 0.8);
        let first = p.path.first().unwrap();
        let last = p.path.last().unwrap();
        assert_eq!(first.time, 0.0);
        assert_eq!(last.time, trajectory.duration());
        for w in p.path.windows(2) {
            let dt = w[1].time - w[0].time;
            assert!(dt > 0.0 && dt <= PREVIEW_STEP + 1e-12, "{dt}");
        }
        let s = trajectory.sample(1.0);
        let k = p
            .path
            .iter()
            .position(|x| (x.time - 1.0).abs() < 1e-9)
            .unwrap();
        assert_eq!((p.path[k].dcm, p.path[k].com), (s.dcm, s.com_position));
        assert_eq!(
            p.footholds.iter().map(|f| f.0).collect::<Vec<_>>(),
            plan.footsteps.iter().map(|f| f.side).collect::<Vec<_>>()
        );
        // ahead(): strictly after `from`, up to and including `from + horizon`.
        let a = p.ahead(1.0, 0.1);
        assert_eq!(a.len(), 5, "{a:?}");
        assert!(a[0].time > 1.0 && a[4].time <= 1.1 + 1e-12);
        assert!(p.ahead(1e9, 1.0).is_empty());
    }

    #[test]
    fn the_support_polygon_is_the_loaded_soles_closed() {
        let (preview, s, config) = walk_until(1.2);
        // Single support on the right foot at 1.2 s (the left swings to 0.25 m).
        assert_eq!(
            (s.desired.phase.left, s.desired.phase.right),
            (FootContact::Swing, FootContact::Flat),
            "{:?}",
            s.desired.phase
        );
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let m = find(&a, ns::SUPPORT_POLYGON, 0);
        assert_eq!(m.points.len(), 5);
        assert_eq!(m.points[0], m.points[4]);
        assert_eq!(m.color, colors::SUPPORT_POLYGON);
        let corners = config.foot.corners(&s.desired.right_foot);
        for p in &m.points[..4] {
            assert!(corners.iter().any(|c| (c - v(p)).norm() < 1e-9), "{p:?}");
            assert!(p.z.abs() < 1e-12);
        }
        // Standing on both feet: the hull of eight corners is a rectangle of four.
        let (c, config) = standing_controller();
        let s = *c.setpoint();
        let standing = PlanPreview::standing(0, &s.desired, config.vrp_height);
        let b = markers(&s, &standing, "world", Time::default(), &config.foot);
        assert_eq!(find(&b, ns::SUPPORT_POLYGON, 0).points.len(), 5);
    }

    #[test]
    fn the_vrp_sphere_is_the_commanded_vrp() {
        let (preview, s, config) = walk_until(0.9);
        let a = markers(&s, &preview, "world", Time::default(), &config.foot);
        let m = find(&a, ns::VRP, 0);
        assert_eq!(v(&m.pose.position), s.command.vrp);
        assert_eq!(m.scale.x, VRP_DIAMETER);
        assert_eq!(m.color, colors::VRP);
        assert!(m.points.is_empty());
    }

    #[test]
    fn long_plans_are_bounded_in_samples_and_footholds_drawn() {
        assert_eq!(foothold_window(5, Some(3)), 0..5);
        let n = MAX_FOOTHOLDS_DRAWN;
        assert_eq!(foothold_window(1000, None), 0..n);
        assert_eq!(foothold_window(1000, Some(10)), 0..n);
        assert_eq!(
            foothold_window(1000, Some(500)),
            500 - n / 4..500 - n / 4 + n
        );
        assert_eq!(foothold_window(1000, Some(999)), 1000 - n..1000);
        // 1000 footholds of 3 s each: 3000 s of plan, sampled within the bound.
        let mut text = String::from(
            "support: single\nstart: rest\nending: between_feet\nvrp_height: 0.8\n\
             initial_com: [0.0, 0.0, 0.8]\nfootsteps:\n",
        );
        for i in 0..1000 {
            let (side, y) = if i % 2 == 0 {
                ("left", 0.1)
            } else {
                ("right", -0.1)
            };
            let x = if i < 2 { 0.0 } else { 0.05 * f64::from(i - 1) };
            text.push_str(&format!(
                "  - {{side: {side}, position: [{x}, {y}, 0.0], yaw: 0.0, duration: 3.0}}\n"
            ));
        }
        let plan = Plan::from_yaml_str(&text).unwrap();
        let trajectory = Trajectory::new(&plan).unwrap();
        assert!(trajectory.duration() > 2900.0);
        let p = PlanPreview::of_trajectory(1, &trajectory);
        assert!(p.path.len() <= MAX_PREVIEW_SAMPLES, "{}", p.path.len());
        assert!(p.path.len() > MAX_PREVIEW_SAMPLES / 2);
        assert_eq!(p.path.last().unwrap().time, trajectory.duration());
        assert_eq!(p.footholds.len(), 1000);
        let mut s = *Controller::new(ControllerConfig::default())
            .unwrap()
            .setpoint();
        s.state = ControllerState::Walking;
        s.plan_id = 1;
        s.desired.footstep_index = 600;
        let foot = ControllerConfig::default().foot;
        let a = markers(&s, &p, "world", Time::default(), &foot);
        let drawn =
            find(&a, ns::FOOTHOLDS, 0).points.len() + find(&a, ns::FOOTHOLDS, 1).points.len();
        assert_eq!(drawn, 8 * MAX_FOOTHOLDS_DRAWN);
    }

    #[test]
    fn the_marker_period_follows_the_rate() {
        assert_eq!(marker_period(1000.0), 100);
        assert_eq!(marker_period(500.0), 50);
        assert_eq!(marker_period(250.0), 25);
        assert_eq!(marker_period(5.0), 1);
        assert_eq!(marker_period(f64::NAN), 1);
    }

    #[test]
    fn the_selector_adopts_the_preview_of_the_accepted_plan() {
        let (preview, s, _) = walk_until(0.3);
        let boxed = |id: u32| {
            Box::new(PlanPreview {
                plan_id: id,
                ..preview.clone()
            })
        };
        let mut sel = PreviewSelector::default();
        let mut standing = s;
        standing.state = ControllerState::Standing;
        assert!(sel.for_setpoint(&standing).is_none());
        sel.offer(boxed(5));
        sel.offer(boxed(6));
        sel.offer(boxed(7));
        sel.refused(5);
        assert_eq!(sel.pending(), 2);
        // Plan 6 never reached the loop (its hand-off was full); 7 was accepted.
        sel.accepted(7);
        assert_eq!(sel.pending(), 0);
        assert_eq!(sel.for_setpoint(&s).map(|p| p.plan_id), Some(7));
        assert!(sel.for_setpoint(&standing).is_none());
        // A setpoint of a newer plan before its Accepted event: adopted from the pending ones.
        sel.offer(boxed(8));
        let mut next = s;
        next.plan_id = 8;
        assert_eq!(sel.for_setpoint(&next).map(|p| p.plan_id), Some(8));
        sel.accepted(8); // no pending preview of 8 left: nothing changes
        assert_eq!(sel.for_setpoint(&next).map(|p| p.plan_id), Some(8));
        // An unknown plan: no preview.
        next.plan_id = 9;
        assert!(sel.for_setpoint(&next).is_none());
        for id in 0..40 {
            sel.offer(boxed(id));
        }
        assert_eq!(sel.pending(), MAX_PENDING_PREVIEWS);
    }
}
