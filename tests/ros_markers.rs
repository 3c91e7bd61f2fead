//! The RViz markers (`/dcm/markers`, `visualization_msgs/MarkerArray`):
//!
//! * the marker structs encode exactly the CDR bytes of the ROS 2 Jazzy definitions (rosbags'
//!   Jazzy type store decodes and re-encodes them to the same bytes);
//! * a Cyclone DDS subscriber (`tests/interop/sub_markers.py`, the types of
//!   `tests/interop/ros_types.py`) decodes the node's markers while it walks a plan, and they
//!   are what the node's setpoints say (arrows = foot forces × 1 mm/N, VRP, footholds, paths);
//! * the picture of a demo-like walk's markers renders (`DCM_WALKING_WRITE_DOCS=1` writes it to
//!   `docs/markers.png`, the README's picture).
//!
//! The DDS test uses ROS domain 181 (no other test does) and, like every DDS test, runs inside
//! a private network namespace under `scripts/test-all`.

mod ros_support;

use std::collections::HashMap;
use std::process::Command;
use std::time::{Duration, Instant};

use dcm_walking::core::controller::{ComEstimate, Controller, PlanBuilder, Setpoint};
use dcm_walking::core::plan::Plan;
use dcm_walking::ros::context::DdsConfig;
use dcm_walking::ros::markers::{self, ns, PlanPreview, FORCE_SCALE, LAYOUT, MARKER_COUNT};
use dcm_walking::ros::msg::{
    self, ColorRGBA, CompressedImage, Header, Marker, MarkerArray, MeshFile, Point, Pose,
    Quaternion, Time, UVCoordinate, Vector3,
};
use dcm_walking::ros::node::NodeConfig;
use dcm_walking::ros::topics;
use dcm_walking_tools::picture::{plot_markers, PICTURE_SIZE};
use dcm_walking_tools::publish::PlanClient;
use ros_support::{
    assert_same, cdr_case, crate_path, interop_script, python, serial_dds_test, to_value,
    write_cdr_cases, PythonChild, Running,
};
use serde_json::Value;

/// Domain id of this file's DDS test (distinct from every other DDS test in the suite).
const DOMAIN_MARKERS: u16 = 181;

// ------------------------------------------------------------------------------------------
// CDR bytes vs the Jazzy definitions

fn color(a: f32) -> ColorRGBA {
    ColorRGBA {
        r: a,
        g: a + 0.125,
        b: a + 0.25,
        a: 1.0 - a,
    }
}

fn point(a: f64) -> Point {
    Point {
        x: a,
        y: a + 0.25,
        z: a - 0.5,
    }
}

fn header(k: i32) -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000 + k,
            nanosec: 987_654_321,
        },
        frame_id: "odom".to_owned(),
    }
}

/// A marker with a distinct value in every field (texture, UVs and mesh included), so a
/// swapped field or a wrong width cannot decode to the same thing.
fn full_marker() -> Marker {
    Marker {
        header: header(1),
        ns: "footholds".to_owned(),
        id: -3,
        r#type: Marker::TRIANGLE_LIST,
        action: Marker::DELETE,
        pose: Pose {
            position: point(1.5),
            orientation: Quaternion::from_yaw(0.25),
        },
        scale: Vector3 {
            x: 0.5,
            y: 0.75,
            z: 1.25,
        },
        color: color(0.5),
        lifetime: msg::Duration {
            sec: 3,
            nanosec: 500,
        },
        frame_locked: true,
        points: vec![point(0.0), point(1.0), point(2.0)],
        colors: vec![color(0.0), color(0.25), color(0.375)],
        texture_resource: "embedded://sole".to_owned(),
        texture: CompressedImage {
            header: header(2),
            format: "png".to_owned(),
            data: vec![0x89, b'P', b'N', b'G', 7],
        },
        uv_coordinates: vec![
            UVCoordinate { u: 0.25, v: 0.5 },
            UVCoordinate { u: 0.75, v: 1.0 },
        ],
        text: "step 3".to_owned(),
        mesh_resource: "package://dcm_walking/foot.stl".to_owned(),
        mesh_file: MeshFile {
            filename: "foot.stl".to_owned(),
            data: vec![1, 2, 3],
        },
        mesh_use_embedded_materials: true,
    }
}

#[test]
fn marker_structs_encode_the_cdr_of_the_jazzy_definitions() {
    let (_, setpoint) = demo_walk(1.0);
    let config = NodeConfig::default();
    let standing = PlanPreview::standing(0, &setpoint.desired, config.controller.vrp_height);
    let built = markers::markers(
        &setpoint,
        &standing,
        "world",
        Time::default(),
        &config.controller.foot,
    );
    let cases = vec![
        cdr_case(msg::Duration {
            sec: -2,
            nanosec: 999_999_999,
        }),
        cdr_case(color(0.125)),
        cdr_case(UVCoordinate { u: 0.5, v: 0.25 }),
        cdr_case(MeshFile {
            filename: "a.dae".to_owned(),
            data: vec![9, 8],
        }),
        cdr_case(CompressedImage {
            header: header(3),
            format: "jpeg".to_owned(),
            data: vec![],
        }),
        cdr_case(full_marker()),
        cdr_case(Marker::default()),
        cdr_case(MarkerArray {
            markers: vec![full_marker(), Marker::default()],
        }),
        cdr_case(MarkerArray::default()),
        cdr_case(built),
    ];
    let (dir, file) = write_cdr_cases("markers", &cases);
    let out = Command::new(python())
        .arg(interop_script("check_markers_cdr.py"))
        .arg(&file)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("cannot run the interop Python");
    std::fs::remove_dir_all(&dir).unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "check_markers_cdr.py failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The Jazzy field list of Marker, from rosbags, is the Rust struct's.
    let marker_fields: Vec<&str> = stdout
        .lines()
        .find_map(|l| l.strip_prefix("fields visualization_msgs/msg/Marker "))
        .expect("Marker fields")
        .split(',')
        .collect();
    let rust_fields: Vec<String> = to_value(&Marker::default())
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(marker_fields, rust_fields);
    let decoded: Vec<(&str, Value)> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("case "))
        .filter_map(|l| l.split_once(' '))
        .map(|(name, json)| (name, serde_json::from_str(json).unwrap()))
        .collect();
    assert_eq!(decoded.len(), cases.len(), "{stdout}");
    for ((name, _, rust), (py_name, ros)) in cases.iter().zip(&decoded) {
        assert_eq!(name, py_name);
        assert_same(rust, ros, name);
    }
}

// ------------------------------------------------------------------------------------------
// A demo-like walk offline, and its picture

/// The default demo walk (config/plans/walk.yaml).
fn demo_plan() -> Plan {
    let text = std::fs::read_to_string(crate_path("config/plans/walk.yaml")).unwrap();
    Plan::from_yaml_str(&text).unwrap()
}

/// Walks the demo plan on the node's default controller with perfect estimates at 1 kHz
/// until the first tick at or after plan time `until` for which `stop` holds; returns the
/// plan's preview and that setpoint.
fn walk_to(until: f64, stop: impl Fn(&Setpoint) -> bool) -> (PlanPreview, Setpoint) {
    let config = NodeConfig::default().controller;
    let mut controller = Controller::new(config.clone()).unwrap();
    let tick = |c: &mut Controller, now: f64, s: &Setpoint| {
        let e = ComEstimate {
            time: now,
            com_position: s.desired.com_position,
            com_velocity: s.desired.com_velocity,
        };
        *c.tick(now, Some(&e))
    };
    let first = *controller.setpoint();
    let mut s = tick(&mut controller, 0.0, &first);
    let mut builder = PlanBuilder::new(&config).unwrap();
    let mut prepared = builder
        .prepare(&demo_plan(), 1, &controller.plan_reference().unwrap(), 0.0)
        .unwrap();
    let preview = PlanPreview::of_prepared(&prepared);
    controller.accept(&mut prepared, 0.001).unwrap();
    for k in 1..60_000 {
        let now = f64::from(k) * 1e-3;
        s = tick(&mut controller, now, &s);
        if s.desired.time >= until && stop(&s) {
            return (preview, s);
        }
    }
    panic!("the demo walk never reached plan time {until} s with the wanted phase");
}

fn demo_walk(until: f64) -> (PlanPreview, Setpoint) {
    walk_to(until, |_| true)
}

#[test]
fn the_markers_of_a_demo_walk_render_as_a_picture() {
    // Double support at the start of the turn, the load going from the right foot to the
    // left: both feet loaded, both arrows up.
    let (preview, s) = walk_to(2.85, |s| {
        s.desired.phase.transfer.is_some_and(|t| t.progress >= 0.4)
    });
    assert!(s.distribution.feet.left.active && s.distribution.feet.right.active);
    let config = NodeConfig::default();
    let array = markers::markers(
        &s,
        &preview,
        &config.world_frame,
        Time::default(),
        &config.controller.foot,
    );
    assert_eq!(array.markers.len(), MARKER_COUNT);
    let dir = std::env::temp_dir().join(format!("dcm_walking_markers_png_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("markers.png");
    let title = format!(
        "/dcm/markers of the demo walk (config/plans/walk.yaml) at plan time {:.2} s",
        s.desired.time
    );
    plot_markers(&path, &title, &array).unwrap();
    let image = image::open(&path).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), PICTURE_SIZE);
    // Every marker colour is on the picture.
    for m in &array.markers {
        let c = &m.color;
        let want = [c.r, c.g, c.b].map(|v| (v * 255.0).round() as i32);
        let found = image.pixels().any(|p| {
            p.0.iter()
                .zip(want)
                .all(|(&got, w)| (i32::from(got) - w).abs() <= 2)
        });
        assert!(found, "no pixel of {} / {} ({want:?})", m.ns, m.id);
    }
    if std::env::var_os("DCM_WALKING_WRITE_DOCS").is_some() {
        plot_markers(&crate_path("docs/markers.png"), &title, &array).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

// ------------------------------------------------------------------------------------------
// The node's markers, decoded by Cyclone DDS

/// Five footholds, 3.7 s: three left, two right, a turn of 0.2 rad.
const WALK: &str = "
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

fn vec_of(p: &Point) -> [f64; 3] {
    [p.x, p.y, p.z]
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

fn find<'a>(array: &'a MarkerArray, ns: &str, id: i32) -> &'a Marker {
    array
        .markers
        .iter()
        .find(|m| m.ns == ns && m.id == id)
        .unwrap_or_else(|| panic!("no marker {ns}/{id}"))
}

#[test]
fn cyclone_subscriber_decodes_the_nodes_markers_while_it_walks() {
    let _serial = serial_dds_test();
    let dds = DdsConfig::loopback(DOMAIN_MARKERS).unwrap();
    let mut running = Running::start(DOMAIN_MARKERS);
    let recorder = ros_support::SetpointRecorder::new(DOMAIN_MARKERS);
    recorder.wait_first(Duration::from_secs(10));
    let client = PlanClient::new(&dds, "markers_test_planner", "world").unwrap();
    client.wait_for_node(Duration::from_secs(10)).unwrap();
    // 6 s of arrays at 10 Hz from when the subscriber matched.
    let wanted = 60;
    let samples_file =
        std::env::temp_dir().join(format!("dcm_walking_markers_{}.txt", std::process::id()));
    let mut child = PythonChild::spawn(
        DOMAIN_MARKERS,
        &interop_script("sub_markers.py"),
        &[
            topics::MARKERS,
            &wanted.to_string(),
            "40",
            samples_file.to_str().unwrap(),
        ],
    );
    // Standing for a while (the subscriber starts and matches), then the walk.
    let mut setpoints = recorder.record_for(Duration::from_millis(2500));
    let plan = Plan::from_yaml_str(WALK).unwrap();
    client.send(&plan, 77).unwrap();
    let deadline = Instant::now() + Duration::from_secs(45);
    while child.is_running() {
        if Instant::now() >= deadline {
            let output = child.kill_and_output();
            let node = running.stop();
            let samples =
                std::fs::read_to_string(&samples_file).map_or(0, |text| text.lines().count());
            panic!(
                "the Cyclone marker subscriber had {samples} of {wanted} arrays after 45 s:\n\
                 {output}\nnode: {node}"
            );
        }
        setpoints.extend(recorder.record_for(Duration::from_millis(100)));
    }
    let out = child.finish();
    assert!(
        out.stdout.contains(&format!("done {wanted}")),
        "{}",
        out.stdout
    );
    running.assert_alive();
    let node = running.stop();
    drop(client);

    let text = std::fs::read_to_string(&samples_file).unwrap();
    std::fs::remove_file(&samples_file).unwrap();
    let arrays: Vec<MarkerArray> = text
        .lines()
        .filter_map(|l| l.strip_prefix("sample "))
        .map(|json| {
            serde_json::from_str(json).unwrap_or_else(|e| panic!("not a MarkerArray ({e}): {json}"))
        })
        .collect();
    assert_eq!(arrays.len(), wanted);
    let by_stamp: HashMap<(i32, u32), &msg::Setpoint> = setpoints
        .iter()
        .map(|s| ((s.header.stamp.sec, s.header.stamp.nanosec), s))
        .collect();

    let mut matched = 0;
    let (mut walking, mut standing, mut swing, mut both, mut long_paths) = (0, 0, 0, 0, 0);
    for (k, array) in arrays.iter().enumerate() {
        // The fixed layout: namespaces, ids, types; one frame and stamp; ADD, forever.
        let layout: Vec<(&str, i32, i32)> = array
            .markers
            .iter()
            .map(|m| (m.ns.as_str(), m.id, m.r#type))
            .collect();
        assert_eq!(layout, LAYOUT, "array {k}");
        let stamp = array.markers[0].header.stamp;
        for m in &array.markers {
            assert_eq!(m.header.frame_id, "world", "array {k} {}", m.ns);
            assert_eq!(m.header.stamp, stamp, "array {k} {}", m.ns);
            assert_eq!(m.action, Marker::ADD);
            assert_eq!(m.lifetime, msg::Duration::default());
            assert!(!m.frame_locked);
            assert!(m.color.a > 0.0);
        }
        let Some(s) = by_stamp.get(&(stamp.sec, stamp.nanosec)) else {
            continue;
        };
        matched += 1;
        // The arrows are the published foot forces at 1 mm/N, from the CoPs.
        for (id, foot) in [(0, &s.left), (1, &s.right)] {
            let arrow = find(array, ns::CONTACT_FORCE, id);
            assert_eq!(arrow.points.len(), 2);
            assert!(
                close(vec_of(&arrow.points[0]), vec_of(&foot.cop), 1e-12),
                "array {k}: arrow {id} starts at {:?}, CoP {:?}",
                arrow.points[0],
                foot.cop
            );
            let f = foot.wrench.force;
            let d = [
                arrow.points[1].x - arrow.points[0].x,
                arrow.points[1].y - arrow.points[0].y,
                arrow.points[1].z - arrow.points[0].z,
            ];
            assert!(
                close(
                    d,
                    [f.x * FORCE_SCALE, f.y * FORCE_SCALE, f.z * FORCE_SCALE],
                    1e-12
                ),
                "array {k}: arrow {id} {d:?} vs force {f:?}"
            );
        }
        let vrp = find(array, ns::VRP, 0);
        assert_eq!(vec_of(&vrp.pose.position), vec_of(&s.commanded_vrp));
        let dcm = find(array, ns::DCM_PATH, 0);
        assert_eq!(vec_of(&dcm.points[0]), vec_of(&s.dcm));
        assert_eq!(
            vec_of(&find(array, ns::COM_PATH, 0).points[0]),
            vec_of(&s.com_position)
        );
        let soles = |id| find(array, ns::FOOTHOLDS, id).points.len();
        if s.state == msg::Setpoint::STATE_WALKING && s.plan_id == 77 {
            walking += 1;
            assert_eq!((soles(0), soles(1)), (3 * 8, 2 * 8), "array {k}");
            // The path ahead; only in the last 20 ms of the plan there is no sample after now.
            if dcm.points.len() > 2 {
                long_paths += 1;
            }
            let loaded = [&s.left, &s.right].map(|f| f.contact != msg::FootWrench::CONTACT_SWING);
            if loaded == [true, true] {
                both += 1;
            } else {
                swing += 1;
            }
            let polygon = &find(array, ns::SUPPORT_POLYGON, 0).points;
            assert!(polygon.len() >= 4 && polygon[0] == polygon[polygon.len() - 1]);
        } else {
            standing += 1;
            assert_eq!((soles(0), soles(1)), (8, 8), "array {k}");
            assert_eq!(dcm.points.len(), 2);
        }
    }
    assert!(
        matched >= wanted * 9 / 10,
        "only {matched} of {wanted} arrays have the stamp of a recorded setpoint"
    );
    // 3.7 s of walking at 10 Hz, in single and double support, and standing after it.
    assert!(walking >= 25, "{walking} walking arrays");
    assert!(
        long_paths + 1 >= walking,
        "{long_paths} of {walking} with a path ahead"
    );
    assert!(
        swing >= 5 && both >= 5,
        "single support {swing}, double {both}"
    );
    assert!(standing >= 5, "{standing} standing arrays");

    // About 10 Hz: every 100th tick of the 1 kHz loop.
    let stamps: Vec<f64> = arrays
        .iter()
        .map(|a| a.markers[0].header.stamp.as_secs_f64())
        .collect();
    let mut gaps: Vec<f64> = stamps.windows(2).map(|w| w[1] - w[0]).collect();
    gaps.sort_by(f64::total_cmp);
    let median = gaps[gaps.len() / 2];
    assert!((median - 0.1).abs() < 0.01, "median gap {median} s");

    let stats = node
        .publishers
        .iter()
        .find(|t| t.topic == topics::MARKERS)
        .expect("the markers publisher in the report");
    assert!(stats.stats.sent >= wanted as u64, "{node}");
    assert_eq!(stats.stats.failed, 0, "{node}");
}
