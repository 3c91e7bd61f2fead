//! The robot model from a URDF string: total mass, centre of mass at a nominal joint
//! configuration, the sole frames and rectangles of the two feet, and the nominal CoM height
//! above the soles (a default for Δz_vrp of (2.6); docs/theory.md §6).
//!
//! Parsing a string is pure; reading the file is the caller's job.
//!
//! # Frames and kinematics
//! Everything is expressed in the frame of the *root link* (the one link that is no joint's
//! child) at the nominal configuration. Forward kinematics follows the URDF convention: the
//! pose of a child link is `T_parent · T_origin(xyz, rpy) · T_joint(q)`, with
//! `R(rpy) = Rz(yaw) · Ry(pitch) · Rx(roll)`; a revolute or continuous joint rotates by `q` \[rad\]
//! about its (normalised) axis, a prismatic joint translates by `q` \[m\] along it. Fixed,
//! floating, planar and spherical joints contribute their origin only (they sit at their zero
//! position and take no nominal value).
//!
//! # Which links must carry an `<inertial>`
//! Every link that is the child of a *movable* joint (revolute, continuous, prismatic, floating,
//! planar, spherical) is a body and must have an `<inertial>` with a positive mass. The root link
//! and children of fixed joints may omit it: they are then massless frames (a sole or IMU
//! frame, a dummy base). Any `<inertial>` that is present must have a positive, finite mass.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion};
use serde::Deserialize;
use thiserror::Error;

use super::check::{positive, InvalidValue};
use super::types::{Side, Vec3};

/// The rectangle of a foot sole given in the configuration (instead of a collision box).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoleConfig {
    /// Sole length along the foot link's x axis (heel → toe) \[m\].
    pub length: f64,
    /// Sole width along the foot link's y axis \[m\].
    pub width: f64,
    /// Sole centre in the foot link frame \[m\]; the same offset is used for both feet.
    pub offset: Vec3,
}

/// What the URDF alone does not say: which links are the feet, the nominal joint
/// configuration and, optionally, the sole rectangle.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Name of the left foot link in the URDF.
    pub left_foot_link: String,
    /// Name of the right foot link in the URDF.
    pub right_foot_link: String,
    /// Nominal position of movable joints by joint name: \[rad\] for revolute/continuous,
    /// \[m\] for prismatic joints. Joints not named are at 0.
    #[serde(default)]
    pub nominal_joint_positions: BTreeMap<String, f64>,
    /// The sole rectangle; `None` takes it from a box collision geometry of each foot link
    /// (its x/y extents, the centre of its bottom (−z) face as the sole centre).
    #[serde(default)]
    pub sole: Option<SoleConfig>,
}

/// A sole frame at the nominal configuration: its centre and orientation in the root-link
/// frame, and its rectangle (x: heel → toe, y: leftward, z: out of the sole, up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoleFrame {
    /// Sole centre in the root-link frame \[m\].
    pub position: Vec3,
    /// Orientation of the sole frame in the root-link frame.
    pub rotation: Rotation3<f64>,
    /// Sole length along the sole x axis \[m\].
    pub length: f64,
    /// Sole width along the sole y axis \[m\].
    pub width: f64,
}

impl SoleFrame {
    /// Unit normal of the sole (its z axis) in the root-link frame.
    pub fn normal(&self) -> Vec3 {
        self.rotation * Vec3::z()
    }
}

/// Why a URDF or a robot configuration was refused.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum RobotError {
    /// The text is not well-formed URDF XML (or an element urdf-rs needs is missing).
    #[error("malformed URDF: {message}")]
    MalformedXml {
        /// The parser's message.
        message: String,
    },
    /// The URDF declares no link at all.
    #[error("the URDF declares no link")]
    MissingLink,
    /// Two links have the same name.
    #[error("link `{link}` is declared twice")]
    DuplicateLink {
        /// The repeated link name.
        link: String,
    },
    /// Two joints have the same name.
    #[error("joint `{joint}` is declared twice")]
    DuplicateJoint {
        /// The repeated joint name.
        joint: String,
    },
    /// A link's mass is zero or negative.
    #[error("link `{link}` has a non-positive mass {mass} kg")]
    NonPositiveMass {
        /// The link.
        link: String,
        /// The offending mass \[kg\].
        mass: f64,
    },
    /// A link that is moved by a joint has no `<inertial>` (see the module doc for the rule).
    #[error("link `{link}` (child of movable joint `{joint}`) has no <inertial>")]
    MissingInertial {
        /// The link without inertial.
        link: String,
        /// The movable joint whose child it is.
        joint: String,
    },
    /// A foot link named in the configuration is not in the URDF.
    #[error("{side:?} foot link `{link}` is not in the URDF")]
    UnknownFootLink {
        /// Which foot.
        side: Side,
        /// The configured link name.
        link: String,
    },
    /// A joint names a parent or child link that the URDF does not declare.
    #[error("joint `{joint}` names an unknown {role} link `{link}`")]
    UnknownJointLink {
        /// The joint.
        joint: String,
        /// "parent" or "child".
        role: &'static str,
        /// The unknown link name.
        link: String,
    },
    /// The joints do not form a tree: a link has two parents, or a cycle not reachable
    /// from the root.
    #[error("kinematic loop at link `{link}`")]
    KinematicLoop {
        /// A link on (or cut off by) the loop.
        link: String,
    },
    /// More than one link is no joint's child (the robot is not one tree).
    #[error("several root links: {roots:?}")]
    SeveralRoots {
        /// The parentless links.
        roots: Vec<String>,
    },
    /// No sole configuration was given and a foot link has no box collision geometry.
    #[error("{side:?} foot link `{link}` has no box collision and no sole is configured")]
    NoSoleGeometry {
        /// Which foot.
        side: Side,
        /// The foot link.
        link: String,
    },
    /// A number in the URDF or the configuration is NaN or infinite.
    #[error("{field} is not finite: {value}")]
    NonFinite {
        /// Where the number is, e.g. "joint `knee` origin xyz".
        field: String,
        /// The offending value.
        value: f64,
    },
    /// The configuration gives a nominal position for a joint the URDF does not have.
    #[error("nominal position given for unknown joint `{joint}`")]
    UnknownJoint {
        /// The configured joint name.
        joint: String,
    },
    /// The configuration gives a nominal position for a joint that does not move by one
    /// coordinate (fixed, floating, planar, spherical).
    #[error("nominal position given for joint `{joint}`, which is not revolute, continuous or prismatic")]
    NotSingleDof {
        /// The joint.
        joint: String,
    },
    /// A nominal joint position lies outside the URDF limits of a revolute or prismatic joint.
    #[error("nominal position {value} of joint `{joint}` is outside [{lower}, {upper}]")]
    OutsideLimits {
        /// The joint.
        joint: String,
        /// The nominal position \[rad\] or \[m\].
        value: f64,
        /// Lower limit \[rad\] or \[m\].
        lower: f64,
        /// Upper limit \[rad\] or \[m\].
        upper: f64,
    },
    /// A movable joint has a zero axis.
    #[error("joint `{joint}` has a zero axis")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// A sole dimension (configured or from a box), `length` or `width` \[m\], is not > 0.
    #[error("sole {0}")]
    InvalidSole(InvalidValue),
    /// The CoM is not above the soles at the nominal configuration.
    #[error("nominal CoM height above the soles must be positive, got {height} m")]
    ComNotAboveSoles {
        /// The height \[m\].
        height: f64,
    },
}

/// Mass, CoM and sole frames of a robot at its nominal configuration, in the root-link frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    name: String,
    root_link: String,
    mass: f64,
    com: Vec3,
    left_sole: SoleFrame,
    right_sole: SoleFrame,
    link_poses: BTreeMap<String, Isometry3<f64>>,
}

/// How a joint moves its child by its one coordinate.
#[derive(Clone, Copy)]
enum Motion {
    None,
    Rotate(Unit<Vec3>),
    Translate(Unit<Vec3>),
}

/// A parsed joint reduced to what the kinematics needs.
struct JointInfo<'a> {
    name: &'a str,
    child: &'a str,
    origin: Isometry3<f64>,
    motion: Motion,
}

fn check_finite(field: impl FnOnce() -> String, values: &[f64]) -> Result<(), RobotError> {
    match values.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(RobotError::NonFinite {
            field: field(),
            value,
        }),
        None => Ok(()),
    }
}

fn pose_to_isometry(pose: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = pose.xyz.0;
    let [roll, pitch, yaw] = pose.rpy.0;
    // URDF: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's from_euler_angles order.
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

fn check_pose(what: &str, pose: &urdf_rs::Pose) -> Result<(), RobotError> {
    check_finite(|| format!("{what} origin xyz"), &pose.xyz.0)?;
    check_finite(|| format!("{what} origin rpy"), &pose.rpy.0)
}

/// Names of the links that have an `<inertial>` child. urdf-rs gives a missing inertial the
/// default (mass 0), so this scan is what tells "missing" from "zero mass".
fn links_with_inertial(xml: &str) -> Result<BTreeSet<String>, RobotError> {
    use quick_xml::events::Event;
    let malformed = |e: &dyn std::fmt::Display| RobotError::MalformedXml {
        message: e.to_string(),
    };
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut found = BTreeSet::new();
    let mut depth = 0usize;
    let mut current_link: Option<String> = None;
    loop {
        match reader.read_event() {
            Ok(Event::Start(e)) => {
                depth += 1;
                let name = e.local_name();
                if depth == 2 && name.as_ref() == b"link" {
                    current_link = match e.try_get_attribute("name") {
                        Ok(Some(a)) => Some(a.unescape_value().map_err(|e| malformed(&e))?.into()),
                        Ok(None) => None,
                        Err(err) => return Err(malformed(&err)),
                    };
                } else if depth == 3 && name.as_ref() == b"inertial" {
                    if let Some(link) = &current_link {
                        found.insert(link.clone());
                    }
                }
            }
            Ok(Event::Empty(e)) => {
                if depth == 2 && e.local_name().as_ref() == b"inertial" {
                    if let Some(link) = &current_link {
                        found.insert(link.clone());
                    }
                }
            }
            Ok(Event::End(_)) => {
                if depth == 2 {
                    current_link = None;
                }
                depth = depth.saturating_sub(1);
            }
            Ok(Event::Eof) => return Ok(found),
            Ok(_) => {}
            Err(e) => return Err(malformed(&e)),
        }
    }
}

/// The links by name: unique names, finite numbers (inertial origin, mass and inertia,
/// collision origins and box sizes), positive masses where an `<inertial>` is present.
fn read_links<'a>(
    robot: &'a urdf_rs::Robot,
    with_inertial: &BTreeSet<String>,
) -> Result<BTreeMap<&'a str, &'a urdf_rs::Link>, RobotError> {
    let mut links: BTreeMap<&str, &urdf_rs::Link> = BTreeMap::new();
    for link in &robot.links {
        if links.insert(link.name.as_str(), link).is_some() {
            return Err(RobotError::DuplicateLink {
                link: link.name.clone(),
            });
        }
        if with_inertial.contains(&link.name) {
            let inertial = &link.inertial;
            let what = format!("link `{}` inertial", link.name);
            check_pose(&what, &inertial.origin)?;
            let i = &inertial.inertia;
            check_finite(
                || format!("{what} mass/inertia"),
                &[
                    inertial.mass.value,
                    i.ixx,
                    i.ixy,
                    i.ixz,
                    i.iyy,
                    i.iyz,
                    i.izz,
                ],
            )?;
            if inertial.mass.value <= 0.0 {
                return Err(RobotError::NonPositiveMass {
                    link: link.name.clone(),
                    mass: inertial.mass.value,
                });
            }
        }
        for (k, collision) in link.collision.iter().enumerate() {
            let what = format!("link `{}` collision {k}", link.name);
            check_pose(&what, &collision.origin)?;
            if let urdf_rs::Geometry::Box { size } = &collision.geometry {
                check_finite(|| format!("{what} box size"), &size.0)?;
            }
        }
    }
    Ok(links)
}

/// The joints of a URDF, arranged for the kinematics.
struct Joints<'a> {
    /// Every joint by name.
    by_name: BTreeMap<&'a str, &'a urdf_rs::Joint>,
    /// The joint whose child each link is: child link → joint name.
    parent_of: BTreeMap<&'a str, &'a str>,
    /// The joints leaving each link: parent link → its joints.
    children: BTreeMap<&'a str, Vec<JointInfo<'a>>>,
}

/// The joints: unique names, known links, finite numbers, at most one parent per link,
/// an `<inertial>` on every child of a movable joint, usable axes.
fn read_joints<'a>(
    robot: &'a urdf_rs::Robot,
    links: &BTreeMap<&str, &urdf_rs::Link>,
    with_inertial: &BTreeSet<String>,
) -> Result<Joints<'a>, RobotError> {
    let mut joints = Joints {
        by_name: BTreeMap::new(),
        parent_of: BTreeMap::new(),
        children: BTreeMap::new(),
    };
    for joint in &robot.joints {
        let name = joint.name.as_str();
        if joints.by_name.insert(name, joint).is_some() {
            return Err(RobotError::DuplicateJoint {
                joint: joint.name.clone(),
            });
        }
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains_key(link.as_str()) {
                return Err(RobotError::UnknownJointLink {
                    joint: joint.name.clone(),
                    role,
                    link: link.clone(),
                });
            }
        }
        let what = format!("joint `{name}`");
        check_pose(&what, &joint.origin)?;
        check_finite(|| format!("{what} axis"), &joint.axis.xyz.0)?;
        if joint.limit.lower.is_nan() || joint.limit.upper.is_nan() {
            return Err(RobotError::NonFinite {
                field: format!("{what} limit"),
                value: f64::NAN,
            });
        }
        let child = joint.child.link.as_str();
        if joints.parent_of.insert(child, name).is_some() {
            return Err(RobotError::KinematicLoop {
                link: child.to_owned(),
            });
        }
        let movable = !matches!(joint.joint_type, urdf_rs::JointType::Fixed);
        if movable && !with_inertial.contains(child) {
            return Err(RobotError::MissingInertial {
                link: child.to_owned(),
                joint: joint.name.clone(),
            });
        }
        let motion = joint_motion(joint)?;
        joints
            .children
            .entry(joint.parent.link.as_str())
            .or_default()
            .push(JointInfo {
                name,
                child,
                origin: pose_to_isometry(&joint.origin),
                motion,
            });
    }
    Ok(joints)
}

/// How `joint` moves its child by its one coordinate; a revolute, continuous or prismatic
/// joint needs a non-zero axis.
fn joint_motion(joint: &urdf_rs::Joint) -> Result<Motion, RobotError> {
    let axis = || {
        Unit::try_new(Vec3::from(joint.axis.xyz.0), 1e-12).ok_or_else(|| RobotError::ZeroAxis {
            joint: joint.name.clone(),
        })
    };
    Ok(match joint.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Rotate(axis()?),
        urdf_rs::JointType::Prismatic => Motion::Translate(axis()?),
        _ => Motion::None,
    })
}

/// The configured nominal positions: of known single-DoF joints, finite, inside the limits.
fn check_nominal_positions(
    config: &RobotConfig,
    joints_by_name: &BTreeMap<&str, &urdf_rs::Joint>,
) -> Result<(), RobotError> {
    for (joint_name, &q) in &config.nominal_joint_positions {
        let joint =
            joints_by_name
                .get(joint_name.as_str())
                .ok_or_else(|| RobotError::UnknownJoint {
                    joint: joint_name.clone(),
                })?;
        check_finite(|| format!("nominal position of joint `{joint_name}`"), &[q])?;
        match joint.joint_type {
            urdf_rs::JointType::Continuous => {}
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
                let (lower, upper) = (joint.limit.lower, joint.limit.upper);
                // urdf-rs gives absent limits as 0..0 before URDF 1.2: only a real
                // interval is enforced.
                if lower < upper && !(lower..=upper).contains(&q) {
                    return Err(RobotError::OutsideLimits {
                        joint: joint_name.clone(),
                        value: q,
                        lower,
                        upper,
                    });
                }
            }
            _ => {
                return Err(RobotError::NotSingleDof {
                    joint: joint_name.clone(),
                })
            }
        }
    }
    Ok(())
}

/// The one link that is no joint's child (one tree: exactly one root).
fn root_link<'a>(
    robot: &urdf_rs::Robot,
    links: &BTreeMap<&'a str, &urdf_rs::Link>,
    parent_of: &BTreeMap<&str, &str>,
) -> Result<&'a str, RobotError> {
    let roots: Vec<&str> = links
        .keys()
        .copied()
        .filter(|l| !parent_of.contains_key(l))
        .collect();
    match roots.as_slice() {
        [root] => Ok(*root),
        [] => Err(RobotError::KinematicLoop {
            link: robot
                .links
                .first()
                .map(|l| l.name.clone())
                .unwrap_or_default(),
        }),
        _ => Err(RobotError::SeveralRoots {
            roots: roots.iter().map(|s| (*s).to_owned()).collect(),
        }),
    }
}

/// The pose of every link in the root-link frame at the nominal configuration, from the root
/// (iterative, so deep chains cannot overflow); a link not reached is cut off by a loop.
fn forward_kinematics(
    root: &str,
    children: &BTreeMap<&str, Vec<JointInfo<'_>>>,
    config: &RobotConfig,
    links: &BTreeMap<&str, &urdf_rs::Link>,
) -> Result<BTreeMap<String, Isometry3<f64>>, RobotError> {
    let mut link_poses: BTreeMap<String, Isometry3<f64>> = BTreeMap::new();
    let mut stack: Vec<(&str, Isometry3<f64>)> = vec![(root, Isometry3::identity())];
    while let Some((link, pose)) = stack.pop() {
        link_poses.insert(link.to_owned(), pose);
        for joint in children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
            let q = config
                .nominal_joint_positions
                .get(joint.name)
                .copied()
                .unwrap_or(0.0);
            let joint_motion = match joint.motion {
                Motion::None => Isometry3::identity(),
                Motion::Rotate(axis) => Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&axis, q),
                ),
                Motion::Translate(axis) => Isometry3::from_parts(
                    Translation3::from(axis.into_inner() * q),
                    UnitQuaternion::identity(),
                ),
            };
            stack.push((joint.child, pose * joint.origin * joint_motion));
        }
    }
    if let Some(unreached) = links.keys().find(|l| !link_poses.contains_key(**l)) {
        return Err(RobotError::KinematicLoop {
            link: (*unreached).to_owned(),
        });
    }
    Ok(link_poses)
}

/// Total mass m = Σ m_i \[kg\] and CoM c = Σ m_i p_i / m \[m\] (root-link frame), p_i = T_i ·
/// (inertial origin), over the links with an `<inertial>`; m must be positive.
fn mass_and_com(
    root: &str,
    links: &BTreeMap<&str, &urdf_rs::Link>,
    link_poses: &BTreeMap<String, Isometry3<f64>>,
    with_inertial: &BTreeSet<String>,
) -> Result<(f64, Vec3), RobotError> {
    let mut mass = 0.0;
    let mut weighted = Vec3::zeros();
    for (name, pose) in link_poses {
        if !with_inertial.contains(name) {
            continue;
        }
        if let Some(link) = links.get(name.as_str()) {
            let m = link.inertial.mass.value;
            let p = pose * nalgebra::Point3::from(Vec3::from(link.inertial.origin.xyz.0));
            mass += m;
            weighted += p.coords * m;
        }
    }
    if mass <= 0.0 {
        return Err(RobotError::NonPositiveMass {
            link: root.to_owned(),
            mass,
        });
    }
    Ok((mass, weighted / mass))
}

/// The sole frame of foot `side` on link `link_name` (root-link frame): the configured sole
/// rectangle at its offset, or else the bottom face of the link's first box collision.
fn sole_frame(
    side: Side,
    link_name: &String,
    links: &BTreeMap<&str, &urdf_rs::Link>,
    link_poses: &BTreeMap<String, Isometry3<f64>>,
    config: &RobotConfig,
) -> Result<SoleFrame, RobotError> {
    let (Some(link), Some(pose)) = (links.get(link_name.as_str()), link_poses.get(link_name))
    else {
        return Err(RobotError::UnknownFootLink {
            side,
            link: link_name.clone(),
        });
    };
    let (sole_in_link, length, width) = match &config.sole {
        Some(s) => {
            check_finite(
                || "sole configuration".to_owned(),
                &[s.length, s.width, s.offset.x, s.offset.y, s.offset.z],
            )?;
            (
                Isometry3::translation(s.offset.x, s.offset.y, s.offset.z),
                s.length,
                s.width,
            )
        }
        None => {
            let found = link.collision.iter().find_map(|c| match &c.geometry {
                urdf_rs::Geometry::Box { size } => Some((c, size.0)),
                _ => None,
            });
            let (collision, [sx, sy, sz]) = found.ok_or_else(|| RobotError::NoSoleGeometry {
                side,
                link: link_name.clone(),
            })?;
            // The centre of the box's bottom (−z) face, in the box's own axes.
            let bottom = Isometry3::translation(0.0, 0.0, -0.5 * sz);
            (pose_to_isometry(&collision.origin) * bottom, sx, sy)
        }
    };
    positive("length", length)
        .and(positive("width", width))
        .map_err(RobotError::InvalidSole)?;
    let frame = pose * sole_in_link;
    Ok(SoleFrame {
        position: frame.translation.vector,
        rotation: frame.rotation.to_rotation_matrix(),
        length,
        width,
    })
}

impl RobotModel {
    /// Builds the model from URDF text and the configuration. Validates everything once;
    /// any problem gives a [`RobotError`] and no model.
    ///
    /// Checked in this order, the first problem found being the error: the XML; the links
    /// (unique, finite, positive masses); the joints (unique, known links, finite, one parent
    /// per link, inertials on moved links, non-zero axes); the nominal joint positions; one
    /// root and every link reached from it; a positive total mass; the two soles; a CoM above
    /// them.
    pub fn from_urdf_str(xml: &str, config: &RobotConfig) -> Result<RobotModel, RobotError> {
        let robot = urdf_rs::read_from_string(xml).map_err(|e| RobotError::MalformedXml {
            message: e.to_string(),
        })?;
        let with_inertial = links_with_inertial(xml)?;
        if robot.links.is_empty() {
            return Err(RobotError::MissingLink);
        }
        let links = read_links(&robot, &with_inertial)?;
        let joints = read_joints(&robot, &links, &with_inertial)?;
        check_nominal_positions(config, &joints.by_name)?;
        let root = root_link(&robot, &links, &joints.parent_of)?;
        let link_poses = forward_kinematics(root, &joints.children, config, &links)?;
        let (mass, com) = mass_and_com(root, &links, &link_poses, &with_inertial)?;
        let sole = |side, link: &String| sole_frame(side, link, &links, &link_poses, config);
        let left_sole = sole(Side::Left, &config.left_foot_link)?;
        let right_sole = sole(Side::Right, &config.right_foot_link)?;

        let model = RobotModel {
            name: robot.name.clone(),
            root_link: root.to_owned(),
            mass,
            com,
            left_sole,
            right_sole,
            link_poses,
        };
        let height = model.nominal_com_height();
        if height.is_nan() || height <= 0.0 {
            return Err(RobotError::ComNotAboveSoles { height });
        }
        Ok(model)
    }

    /// The robot's name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Name of the root link, whose frame every position here is expressed in.
    pub fn root_link(&self) -> &str {
        &self.root_link
    }

    /// Total mass m \[kg\] (sum over links with an inertial).
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Centre of mass \[m\] in the root-link frame at the nominal configuration.
    pub fn com(&self) -> Vec3 {
        self.com
    }

    /// The left sole frame at the nominal configuration (root-link frame).
    pub fn left_sole(&self) -> &SoleFrame {
        &self.left_sole
    }

    /// The right sole frame at the nominal configuration (root-link frame).
    pub fn right_sole(&self) -> &SoleFrame {
        &self.right_sole
    }

    /// The sole frame of one foot.
    pub fn sole(&self, side: Side) -> &SoleFrame {
        match side {
            Side::Left => &self.left_sole,
            Side::Right => &self.right_sole,
        }
    }

    /// Sole length \[m\] to plan with: the smaller of the two feet (conservative).
    pub fn foot_length(&self) -> f64 {
        self.left_sole.length.min(self.right_sole.length)
    }

    /// Sole width \[m\] to plan with: the smaller of the two feet (conservative).
    pub fn foot_width(&self) -> f64 {
        self.left_sole.width.min(self.right_sole.width)
    }

    /// Midpoint of the two sole centres \[m\], root-link frame.
    pub fn sole_midpoint(&self) -> Vec3 {
        0.5 * (self.left_sole.position + self.right_sole.position)
    }

    /// Lateral distance between the sole centres \[m\], measured along the left sole's y axis
    /// (the nominal step width).
    pub fn sole_separation(&self) -> f64 {
        let lateral = self.left_sole.rotation * Vec3::y();
        (self.left_sole.position - self.right_sole.position).dot(&lateral)
    }

    /// Nominal CoM height above the soles \[m\]: the distance of the CoM from the midpoint of the
    /// sole centres along the mean sole normal. With level soles this is the z difference in
    /// the root frame. A default for Δz_vrp (2.6), which the seed takes as the constant CoM
    /// height of a walk.
    pub fn nominal_com_height(&self) -> f64 {
        let normal = self.left_sole.normal() + self.right_sole.normal();
        let normal = normal.try_normalize(1e-12).unwrap_or_else(Vec3::z);
        (self.com - self.sole_midpoint()).dot(&normal)
    }

    /// Pose of a link in the root-link frame at the nominal configuration, if the link exists.
    pub fn link_pose(&self, link: &str) -> Option<&Isometry3<f64>> {
        self.link_poses.get(link)
    }
}
