//! Targets `footstep_plan_cdr`, `com_state_cdr` and `param_request_cdr`: the CDR payloads of
//! every message the node takes in (`/dcm/footstep_plan`, `/dcm/com_state` and the six
//! `rcl_interfaces` parameter services), decoded as the node decodes them ([`super::cdr`])
//! and then converted, validated and used as the node does.

use std::collections::BTreeMap;

use dcm_walking::core::controller::{ComEstimate, Tuning};
use dcm_walking::core::plan::{PlanError, PlanLimits};
use dcm_walking::core::Vec3;
use dcm_walking::ros::args::ParamValue;
use dcm_walking::ros::markers::{markers, PlanPreview};
use dcm_walking::ros::msg::{ComState, FootstepPlan, MarkerArray};
use dcm_walking::ros::node::io::estimate_from_msg;
use dcm_walking::ros::node::{runtime_handler, NodeConfig, NODE_PARAMETERS};
use dcm_walking::ros::param_decl::{self, ParamDecl};
use dcm_walking::ros::param_server::{
    CycloneHeader, Framed, ParamHandler, ParamStore, Reply, SeqFirst,
};
use dcm_walking::ros::plan_msg::{plan_from_msg, PlanMsgError};
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use rustdds::RepresentationIdentifier;
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::cdr;
use super::plans::check_accepted_plan;
use super::replace;
use super::twin::{self, assert_finite, Twins, WORLD};

/// System time − controller time \[s\] of the harness's node: an estimate stamped
/// `CLOCK_OFFSET + t` holds at controller time `t`.
pub const CLOCK_OFFSET: f64 = 1_700_000_000.0;

/// Ticks the controller runs on after an estimate was offered.
const AFTER_TICKS: u32 = 3;

/// Feeds `data` (the payload of a `/dcm/footstep_plan` sample) to the node's receiving path.
/// Checks:
///
/// * decoding never panics; a decoded message round-trips ([`cdr::assert_round_trip`]);
/// * [`plan_from_msg`] in the node's frame (with the controller's footstep limit) refuses
///   another frame first and too many footsteps next, always with a typed error; a plan it
///   converts that passes `Plan::validate` passes [`check_accepted_plan`];
/// * every converted plan (valid or not: the builder validates) is prepared and accepted as
///   the node does
///   ([`Twins::prepare_and_accept`]): refused, the controller is unchanged; accepted, it walks
///   with finite setpoints. The markers preview of a prepared plan is finite, and the markers
///   of the first walking setpoint encode;
/// * the same plan is offered as the replacement of an example walk (the one `plan_id % 3`
///   picks) at the fraction `stamp.nanosec / 10⁹` of its span ([`replace::check_replacement`]:
///   a typed refusal, or a join continuous in DCM and CoM that keeps the step in progress).
pub fn fuzz_footstep_plan_cdr(data: &[u8]) {
    let Ok((message, rep)) = cdr::decode_topic::<FootstepPlan>(data) else {
        return;
    };
    cdr::assert_round_trip(&message, rep, cdr::decode_topic::<FootstepPlan>);
    let max_footsteps = twin::config().plan_limits.max_footsteps;
    let plan = match plan_from_msg(&message, WORLD, max_footsteps) {
        Ok(plan) => plan,
        Err(e) => {
            if message.header.frame_id != WORLD {
                assert!(matches!(e, PlanMsgError::Frame { .. }), "{e:?}");
            } else if message.footsteps.len() > max_footsteps {
                assert!(
                    matches!(e, PlanMsgError::Plan(PlanError::TooManyFootsteps { .. })),
                    "{e:?}"
                );
            } else {
                assert!(matches!(e, PlanMsgError::Field(_)), "{e:?}");
            }
            assert!(!e.to_string().is_empty());
            return;
        }
    };
    assert_eq!(message.header.frame_id, WORLD);
    if plan.validate(&PlanLimits::default()).is_ok() {
        check_accepted_plan(&plan);
    }
    let at = f64::from(message.header.stamp.nanosec % 1_000_000_000) / 1e9;
    // Refused or not, the checks are in it.
    let _ = replace::check_replacement(&plan, message.plan_id, message.plan_id, at);
    let mut twins = Twins::standing();
    let (preview, accepted) = twins.prepare_and_accept(&plan, message.plan_id);
    let Some(preview) = preview else {
        return;
    };
    check_preview(&preview);
    if accepted {
        let setpoint = *twins.subject.setpoint();
        let array = markers(
            &setpoint,
            &preview,
            WORLD,
            message.header.stamp,
            &twins.config().foot,
        );
        let bytes = cdr::encode(&array, RepresentationIdentifier::CDR_LE);
        assert!(cdr::decode_topic::<MarkerArray>(&bytes).is_ok());
    }
}

fn check_preview(preview: &PlanPreview) {
    for p in &preview.path {
        assert!(
            p.time.is_finite() && p.dcm.iter().chain(p.com.iter()).all(|c| c.is_finite()),
            "preview sample {p:?}"
        );
    }
}

/// Feeds `data` (the payload of a `/dcm/com_state` sample) to the node: decoded,
/// converted with [`estimate_from_msg`] (clock offset [`CLOCK_OFFSET`]) and given to the tick of
/// a standing controller. Checks:
///
/// * decoding never panics; a decoded message round-trips;
/// * the conversion drops exactly the estimates in another frame or with a non-finite
///   position or velocity, and otherwise maps the stamp onto the controller clock and keeps
///   the values;
/// * whatever the estimate, the setpoints of that tick and of the next ones are finite; an
///   estimate the controller rejects (counted in its rejections) leaves that tick's setpoint
///   equal to the one of a twin that got no estimate.
pub fn fuzz_com_state_cdr(data: &[u8]) {
    let Ok((state, rep)) = cdr::decode_topic::<ComState>(data) else {
        return;
    };
    cdr::assert_round_trip(&state, rep, cdr::decode_topic::<ComState>);
    let estimate = estimate_from_msg(&state, WORLD, CLOCK_OFFSET);
    let position = state.position.to_vec3();
    let velocity = state.velocity.to_vec3();
    let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
    let usable = state.header.frame_id == WORLD && finite(&position) && finite(&velocity);
    assert_eq!(
        estimate.is_some(),
        usable,
        "estimate_from_msg kept or dropped the wrong estimate: {state:?}"
    );
    if let Some(e) = &estimate {
        assert_eq!(
            *e,
            ComEstimate {
                time: state.header.stamp.as_secs_f64() - CLOCK_OFFSET,
                com_position: position,
                com_velocity: velocity,
            }
        );
    }
    let mut twins = Twins::standing();
    let rejected_before = twins.subject.stats().estimate_rejections.total();
    let (s, t) = twins.tick(estimate.as_ref(), None);
    assert_finite(&s, "the tick with the estimate");
    let rejected = twins.subject.stats().estimate_rejections.total() > rejected_before;
    if estimate.is_none() || rejected {
        assert_eq!(
            format!("{s:?}"),
            format!("{t:?}"),
            "an unused estimate changed the setpoint"
        );
    }
    for _ in 0..AFTER_TICKS {
        let (s, _) = twins.tick(None, None);
        assert_finite(&s, "a tick after the estimate");
    }
}

/// Feeds `data` to one of the node's parameter services: its first byte modulo 6 picks the
/// service (`list_parameters`, `describe_parameters`, `get_parameters`,
/// `get_parameter_types`, `set_parameters`, `set_parameters_atomically`), the rest is the
/// request's payload, decoded as the node's `ros2_client::Server` decodes it into a [`Framed`]
/// request (both the rmw_fastrtps and the rmw_cyclonedds forms), answered by a
/// [`ParamStore`] of the node's declarations with the node's handler ([`runtime_handler`]).
/// Checks:
///
/// * decoding never panics; a decoded request round-trips, header included;
/// * the answer has one entry per name asked (describe, get, types) or parameter set, with
///   the declared type (`NOT_SET` for undeclared names); `list` names only declared
///   parameters, each at most once, all of them when asked with no prefix and depth 0;
/// * after a set, every stored value passes its declaration, the changed ones are the accepted
///   ones (last one winning), nothing else changed, and what the handler sent to the loop (a
///   [`Tuning`], stance tolerances) equals what the store holds and passes the loop's checks; a
///   refused atomic set changes nothing;
/// * the reply encodes, starts with the request's Cyclone header when it had one, and decodes
///   as the service's response type.
pub fn fuzz_param_request_cdr(data: &[u8]) {
    let Some((&selector, payload)) = data.split_first() else {
        return;
    };
    let mut service = Service::node();
    match selector % 6 {
        0 => {
            let Some(r) = request::<ListParametersRequest>(payload) else {
                return;
            };
            let result = service.store.list(&r.body.prefixes, r.body.depth);
            check_list(&r.body, &result.names);
            check_reply(r.header, ListParametersResponse { result });
        }
        1 => {
            let Some(r) = request::<DescribeParametersRequest>(payload) else {
                return;
            };
            let values = service.store.describe(&r.body.names);
            assert_eq!(values.len(), r.body.names.len());
            for (name, d) in r.body.names.iter().zip(&values) {
                assert_eq!(&d.name, name);
                assert_eq!(d.r#type, declared_type(name), "describe {name:?}");
            }
            check_reply(r.header, DescribeParametersResponse { values });
        }
        2 => {
            let Some(r) = request::<GetParametersRequest>(payload) else {
                return;
            };
            let values = service.store.get(&r.body.names);
            assert_eq!(values.len(), r.body.names.len());
            for (name, v) in r.body.names.iter().zip(&values) {
                assert_eq!(v.ptype, declared_type(name), "get {name:?}");
            }
            check_reply(r.header, GetParametersResponse { values });
        }
        3 => {
            let Some(r) = request::<GetParameterTypesRequest>(payload) else {
                return;
            };
            let values = service.store.types(&r.body.names);
            let expected: Vec<u8> = r.body.names.iter().map(|n| declared_type(n)).collect();
            assert_eq!(values, expected, "get_parameter_types");
            check_reply(r.header, GetParameterTypesResponse { values });
        }
        4 => {
            let Some(r) = request::<SetParametersRequest>(payload) else {
                return;
            };
            let before = service.store.values().clone();
            let (results, changed) = service.store.set(&r.body.parameter, &mut *service.handler);
            assert_eq!(results.len(), r.body.parameter.len());
            let accepted = results.iter().filter(|r| r.successful).count();
            assert_eq!(accepted, changed.len(), "accepted sets and changes differ");
            for (p, result) in r.body.parameter.iter().zip(&results) {
                assert_eq!(
                    result.successful,
                    result.reason.is_empty(),
                    "{p:?}: {result:?}"
                );
            }
            service.check_after_set(&before, &changed);
            check_reply(r.header, SetParametersResponse { results });
        }
        _ => {
            let Some(r) = request::<SetParametersRequest>(payload) else {
                return;
            };
            let before = service.store.values().clone();
            let (result, changed) = service
                .store
                .set_atomically(&r.body.parameter, &mut *service.handler);
            if result.successful {
                assert_eq!(changed.len(), r.body.parameter.len());
            } else {
                assert!(changed.is_empty() && !result.reason.is_empty());
                assert_eq!(
                    service.store.values(),
                    &before,
                    "a refused atomic set changed"
                );
            }
            service.check_after_set(&before, &changed);
            check_reply(r.header, SetParametersAtomicallyResponse { result });
        }
    }
}

/// A request of type `R` decoded from `payload` (`None`: the node drops it), after checking
/// its round trip.
fn request<R>(payload: &[u8]) -> Option<Framed<R>>
where
    R: SeqFirst + Serialize + DeserializeOwned,
{
    let (framed, rep) = cdr::decode_request::<Framed<R>>(payload).ok()?;
    cdr::assert_round_trip(&framed, rep, cdr::decode_request::<Framed<R>>);
    Some(framed)
}

/// The declared ROS type of `name`, `NOT_SET` (0) when the node does not declare it.
fn declared_type(name: &str) -> u8 {
    param_decl::find(NODE_PARAMETERS, name).map_or(0, |d| d.kind.ros_type())
}

fn check_list(request: &ListParametersRequest, names: &[String]) {
    for (i, name) in names.iter().enumerate() {
        assert!(
            param_decl::find(NODE_PARAMETERS, name).is_some(),
            "list_parameters names the undeclared {name:?}"
        );
        assert!(!names[..i].contains(name), "{name:?} listed twice");
        if !request.prefixes.is_empty() {
            assert!(
                request.prefixes.iter().any(|p| name == p
                    || name
                        .strip_prefix(p.as_str())
                        .is_some_and(|r| r.starts_with('.'))),
                "{name:?} is under none of the prefixes {:?}",
                request.prefixes
            );
        }
    }
    if request.prefixes.is_empty() && request.depth == 0 {
        assert_eq!(names.len(), NODE_PARAMETERS.len(), "list_parameters of all");
    }
}

/// The reply to a request with `header`, as the server sends it: encodes, echoes a Cyclone
/// header first, and its body decodes as `T` to the same bytes.
fn check_reply<T: Serialize + DeserializeOwned>(header: Option<CycloneHeader>, body: T) {
    let rep = RepresentationIdentifier::CDR_LE;
    let bytes = cdr::encode_body(&Reply(Framed { header, body }), rep);
    let body = match header {
        None => &bytes[..],
        Some(h) => {
            let mut expected = Vec::new();
            expected.extend_from_slice(&h.guid_words[0].to_le_bytes());
            expected.extend_from_slice(&h.guid_words[1].to_le_bytes());
            expected.extend_from_slice(&h.seq.to_le_bytes());
            assert_eq!(
                bytes.get(..16),
                Some(&expected[..]),
                "the reply's Cyclone header"
            );
            &bytes[16..]
        }
    };
    let (decoded, _) = rustdds::serialization::deserialize_from_cdr_with_rep_id::<T>(body, rep)
        .unwrap_or_else(|e| panic!("the reply does not decode as its response type: {e}"));
    assert_eq!(cdr::encode_body(&decoded, rep), body, "reply round trip");
}

/// The node's parameter store and handler, and the ends of the rings the handler fills.
struct Service {
    store: ParamStore,
    handler: Box<dyn ParamHandler>,
    tuning: rtrb::Consumer<Tuning>,
    stance: rtrb::Consumer<(f64, f64)>,
    vrp_height: f64,
}

/// Capacity of the handler's rings (the node's `PARAM_RING`).
const RING: usize = 8;

impl Service {
    /// As a node started without parameters serves.
    fn node() -> Service {
        let config = NodeConfig::default();
        let store = ParamStore::new(NODE_PARAMETERS, config.parameter_values());
        let (tuning_tx, tuning) = rtrb::RingBuffer::new(RING);
        let (stance_tx, stance) = rtrb::RingBuffer::new(RING);
        let vrp_height = config.controller.vrp_height;
        Service {
            store,
            handler: Box::new(runtime_handler(vrp_height, tuning_tx, stance_tx)),
            tuning,
            stance,
            vrp_height,
        }
    }

    fn double(&self, name: &str) -> f64 {
        match self.store.values().get(name) {
            Some(ParamValue::Double(x)) => *x,
            other => panic!("{name} holds {other:?}, not a double"),
        }
    }

    /// The store after a set from `before` that made `changed`, and what reached the rings.
    fn check_after_set(
        &mut self,
        before: &BTreeMap<&'static str, ParamValue>,
        changed: &[(&'static str, ParamValue)],
    ) {
        let after = self.store.values();
        assert_eq!(
            after.keys().collect::<Vec<_>>(),
            before.keys().collect::<Vec<_>>()
        );
        for (name, value) in after {
            let decl: &ParamDecl =
                param_decl::find(NODE_PARAMETERS, name).expect("stored names are declared");
            assert_eq!(
                decl.check(value).as_ref(),
                Ok(value),
                "{name}: stored value fails its declaration"
            );
            match changed.iter().rev().find(|(n, _)| n == name) {
                Some((_, v)) => {
                    assert!(!decl.read_only, "read-only {name} changed");
                    assert_eq!(value, v, "{name}: the last accepted change is not stored");
                }
                None => assert_eq!(Some(value), before.get(name), "{name} changed unasked"),
            }
        }
        let mut last_tuning = None;
        while let Ok(t) = self.tuning.pop() {
            assert!(
                t.validate(self.vrp_height).is_ok(),
                "the loop gets a tuning it refuses: {t:?}"
            );
            last_tuning = Some(t);
        }
        if let Some(t) = last_tuning {
            let stored = Tuning {
                mass: self.double("mass"),
                k_xi: self.double("k_xi"),
                max_estimate_age: self.double("max_estimate_age"),
            };
            assert_eq!(
                t, stored,
                "the loop's tuning differs from the stored values"
            );
        }
        let mut last_stance = None;
        while let Ok(s) = self.stance.pop() {
            assert!(
                s.0 >= 0.0 && s.1 >= 0.0 && s.0.is_finite() && s.1.is_finite(),
                "stance tolerances {s:?} reach the receiving thread"
            );
            last_stance = Some(s);
        }
        if let Some(s) = last_stance {
            let stored = (
                self.double("stance_position_tolerance"),
                self.double("stance_yaw_tolerance"),
            );
            assert_eq!(
                s, stored,
                "the receiving thread's tolerances differ from the store"
            );
        }
    }
}

/// The raw parameter of `name` = `value` (for structured inputs).
pub fn raw_parameter(name: &str, value: ros2_client::ParameterValue) -> raw::Parameter {
    raw::Parameter {
        name: name.to_owned(),
        value: value.into(),
    }
}
