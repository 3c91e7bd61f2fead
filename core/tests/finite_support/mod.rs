//! The finiteness check of a setpoint, shared by `tests/controller_guards.rs` and the fuzzing
//! harnesses (`tests/fuzz_support`, which the cargo-fuzz targets include by path).

use dcm_walking_core::controller::Setpoint;

/// The first published quantity of `sp` that is NaN or infinite, if any: every vector and
/// scalar by name, then a scan of the Debug text (which prints every `f64` field, so a field
/// added later is covered too).
pub fn non_finite_field(sp: &Setpoint) -> Option<String> {
    let d = &sp.desired;
    let c = &sp.command;
    let w = &sp.distribution;
    let vectors = [
        ("desired.com_position", d.com_position),
        ("desired.com_velocity", d.com_velocity),
        ("desired.dcm", d.dcm),
        ("desired.dcm_velocity", d.dcm_velocity),
        ("desired.vrp", d.vrp),
        ("desired.left_foot", d.left_foot.position),
        ("desired.right_foot", d.right_foot.position),
        ("command.dcm", c.dcm),
        ("command.dcm_error", c.dcm_error),
        ("command.vrp", c.vrp),
        ("command.ecmp", c.ecmp),
        ("command.total_force", c.total_force),
        ("command.contact_force", c.contact_force),
        ("contact_wrench.force", sp.contact_wrench.force),
        ("contact_wrench.torque", sp.contact_wrench.torque),
        ("left.world.force", w.feet.left.world.force),
        ("left.world.torque", w.feet.left.world.torque),
        ("left.sole.force", w.feet.left.sole.force),
        ("left.sole.torque", w.feet.left.sole.torque),
        ("left.cop", w.feet.left.cop),
        ("right.world.force", w.feet.right.world.force),
        ("right.world.torque", w.feet.right.world.torque),
        ("right.sole.force", w.feet.right.sole.force),
        ("right.sole.torque", w.feet.right.sole.torque),
        ("right.cop", w.feet.right.cop),
        ("residual.force", w.residual.force),
        ("residual.torque", w.residual.torque),
    ];
    for (name, v) in vectors {
        if !v.iter().all(|x| x.is_finite()) {
            return Some(format!("{name} = {v:?}"));
        }
    }
    let scalars = [
        ("time", sp.time),
        ("estimate_age", sp.estimate_age),
        ("left.normal_force", w.feet.left.normal_force),
        ("right.normal_force", w.feet.right.normal_force),
        ("desired.left_foot.yaw", d.left_foot.yaw),
        ("desired.right_foot.yaw", d.right_foot.yaw),
    ];
    for (name, v) in scalars {
        if !v.is_finite() {
            return Some(format!("{name} = {v}"));
        }
    }
    let text = format!("{sp:?}");
    text.split(|ch: char| !ch.is_alphanumeric())
        .any(|token| token == "NaN" || token == "inf")
        .then_some(text)
}
