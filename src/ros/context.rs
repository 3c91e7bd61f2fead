//! The DDS context: domain id, discovery range and static peers from the ROS 2 environment
//! variables, and a RustDDS participant built to match them ([`dds_context`]).
//!
//! ros2-client's default context constructor ignores `ROS_DOMAIN_ID`, so it is never used:
//! [`dds_context`] builds the participant with `DomainParticipantBuilder` on
//! [`DdsConfig::domain_id`] and the range below, and every participant of this crate (the node,
//! the mock estimator, `publish-plan`, the demo's recorder and planner) is made by it.
//!
//! # Discovery range (`ROS_AUTOMATIC_DISCOVERY_RANGE`, ROS 2 Iron and later)
//!
//! | range | what the participant does |
//! | --- | --- |
//! | `SUBNET` (also when unset or empty) | RustDDS's defaults: it joins the SPDP and user multicast group 239.255.0.1 on every IPv4 interface with the `MULTICAST` flag (Linux `lo` has none) and sends its announcements there, advertises every IPv4 address of the host (127.0.0.1 included) as unicast locators, and also unicasts its announcements to 127.0.0.1 at the well-known ports of participant ids 0–11, so it finds peers on the subnet and on this host |
//! | `SYSTEM_DEFAULT` | RustDDS's defaults untouched (the same participant as `SUBNET` in RustDDS 0.15) |
//! | `LOCALHOST` | `with_only_networks([127.0.0.1])`: no multicast group is joined or sent to (loopback has no `MULTICAST` flag), only 127.0.0.1 is advertised, and announcements are unicast to 127.0.0.1 (participant ids 0–11): peers on this host only |
//! | `OFF` | `with_only_networks([])` and `same_host_loopback(false)`: no multicast, no announcement is sent to anyone (not even 127.0.0.1) and no locator is advertised, so no other participant, on this host or elsewhere, discovers it or can send to it |
//!
//! `ROS_LOCALHOST_ONLY=1` (Humble) means `LOCALHOST` and, as in `rcl`, wins over
//! `ROS_AUTOMATIC_DISCOVERY_RANGE` (and drops `ROS_STATIC_PEERS`); `ROS_LOCALHOST_ONLY=0` or unset
//! changes nothing.
//!
//! An `OFF` participant therefore exchanges nothing with anybody. RustDDS 0.15 never delivers a
//! writer's samples to a reader of the *same* participant (one [`Context`]) in any range, so a
//! node with `OFF` does not even hear itself; `OFF` exists because ROS 2 defines it. Like every
//! RustDDS participant it still listens on 0.0.0.0: a peer that unicasts an announcement to its
//! well-known port (one that lists this host as a static peer) is recorded and RustDDS tries to
//! announce itself back, but without locators the peer can send it nothing, so no endpoint is
//! matched. `tests/ros_hosts.rs` measures 0 samples for a `LOCALHOST` subscriber on the same
//! host, a `SUBNET` one on the link and one that lists the host as static peer.
//!
//! # Static peers (`ROS_STATIC_PEERS`)
//!
//! Not supported. RustDDS 0.15 has no list of initial (static) peers: the only unicast
//! destinations of its announcements are the fixed 127.0.0.1 ports of `same_host_loopback`,
//! and neither the builder nor the participant lets a caller add one. `ROS_STATIC_PEERS` is
//! parsed (semicolon-separated IPv4/IPv6 addresses or host names, empty entries skipped) and
//! validated, a malformed entry is an error, and [`dds_context`] logs a warning that the peers
//! are ignored. What does work (tested in `tests/ros_hosts.rs`): a peer that lists *this* host
//! among its own static peers (e.g. Cyclone DDS with multicast off and this host in `Peers`)
//! discovers a `SUBNET` participant here, because RustDDS answers an announcement it receives
//! with unicast to the sender's advertised locators.
//!
//! # Isolation
//!
//! RustDDS 0.15 binds its listening sockets to 0.0.0.0 in every range: a range chooses where a
//! participant announces itself and what it advertises, it is not a firewall. The project's
//! tests therefore run in private network namespaces (`scripts/test-all` as root, and CI), with
//! `LOCALHOST` wherever the test does not build its own emulated hosts.

use std::fmt;
use std::net::{IpAddr, Ipv4Addr};

use ros2_client::{Context, Node, NodeName, NodeOptions};
use rustdds::DomainParticipantBuilder;

/// Largest ROS 2 domain id accepted (ROS 2 "About Domain ID": 0..=232 keeps every participant's
/// ports below 65535 on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

/// The address a `LOCALHOST` participant uses for discovery and user traffic.
const LOOPBACK: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

/// Longest accepted `ROS_STATIC_PEERS` entry (rmw's `RMW_DISCOVERY_OPTIONS_STATIC_PEERS_MAX_LENGTH`
/// is 256 with the terminating NUL).
pub const MAX_STATIC_PEER_LENGTH: usize = 255;

/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (ROS 2 Iron and later); see the module documentation for
/// what each does here.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// `SUBNET` (the ROS 2 default when the variable is unset): peers on the local subnet(s)
    /// through multicast, and on this host.
    Subnet,
    /// `SYSTEM_DEFAULT`: the middleware's own defaults (RustDDS's, the same as `Subnet`).
    SystemDefault,
    /// `LOCALHOST`: only peers on this machine (loopback).
    Localhost,
    /// `OFF`: no automatic discovery at all.
    Off,
}

impl DiscoveryRange {
    /// The variable's value for this range, e.g. `SUBNET`.
    pub fn as_str(self) -> &'static str {
        match self {
            DiscoveryRange::Subnet => "SUBNET",
            DiscoveryRange::SystemDefault => "SYSTEM_DEFAULT",
            DiscoveryRange::Localhost => "LOCALHOST",
            DiscoveryRange::Off => "OFF",
        }
    }
}

impl fmt::Display for DiscoveryRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The DDS settings read from the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DdsConfig {
    /// DDS domain id, 0..=[`MAX_DOMAIN_ID`] (`ROS_DOMAIN_ID`, default 0).
    pub domain_id: u16,
    /// Discovery range (`ROS_AUTOMATIC_DISCOVERY_RANGE`, `Localhost` when
    /// `ROS_LOCALHOST_ONLY=1`, `Subnet` when neither is set).
    pub discovery_range: DiscoveryRange,
    /// How many valid entries `ROS_STATIC_PEERS` has (0 when unset, and when
    /// `ROS_LOCALHOST_ONLY=1`). They are not used: see the module documentation.
    pub static_peers: usize,
}

/// A ROS 2 environment variable held a value this crate cannot use.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DdsConfigError {
    /// `ROS_DOMAIN_ID` is not an integer in 0..=232.
    #[error("ROS_DOMAIN_ID={value:?} is invalid: expected an integer in 0..={max}")]
    DomainId {
        /// The variable's value.
        value: String,
        /// The largest accepted id.
        max: u16,
    },
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` is not one of the ROS 2 values.
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE={value:?} is invalid: expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
    )]
    DiscoveryRange {
        /// The variable's value.
        value: String,
    },
    /// `ROS_LOCALHOST_ONLY` is neither 0 nor 1.
    #[error("ROS_LOCALHOST_ONLY={value:?} is invalid: expected 0 or 1")]
    LocalhostOnly {
        /// The variable's value.
        value: String,
    },
    /// An entry of `ROS_STATIC_PEERS` is neither an IP address nor a host name.
    #[error(
        "ROS_STATIC_PEERS={value:?} is invalid: {peer:?} is not an IPv4/IPv6 address or host name \
         (expected addresses or host names separated by ';')"
    )]
    StaticPeer {
        /// The variable's value.
        value: String,
        /// The offending entry.
        peer: String,
    },
}

/// The participant or the `ros2-client` context could not be created.
#[derive(Debug, thiserror::Error)]
pub enum ContextError {
    /// RustDDS refused to build the participant (e.g. no free ports).
    #[error("cannot create the DDS participant on domain {domain_id}: {message}")]
    Participant {
        /// The domain id.
        domain_id: u16,
        /// RustDDS's error, printed.
        message: String,
    },
    /// The node name or namespace is not a valid ROS 2 name, or the node could not be made.
    #[error("cannot create node {namespace}/{name}: {message}")]
    Node {
        /// The namespace.
        namespace: String,
        /// The node's base name.
        name: String,
        /// Why.
        message: String,
    },
    /// `ros2-client` could not set up its context on the participant.
    #[error("cannot create the ROS 2 context on domain {domain_id}: {message}")]
    Context {
        /// The domain id.
        domain_id: u16,
        /// `ros2-client`'s error, printed.
        message: String,
    },
}

impl DdsConfig {
    /// The configuration for an explicit domain and range, no static peers.
    pub fn new(
        domain_id: u16,
        discovery_range: DiscoveryRange,
    ) -> Result<DdsConfig, DdsConfigError> {
        if domain_id > MAX_DOMAIN_ID {
            return Err(DdsConfigError::DomainId {
                value: domain_id.to_string(),
                max: MAX_DOMAIN_ID,
            });
        }
        Ok(DdsConfig {
            domain_id,
            discovery_range,
            static_peers: 0,
        })
    }

    /// The configuration for an explicit domain with `LOCALHOST` discovery (tests).
    pub fn loopback(domain_id: u16) -> Result<DdsConfig, DdsConfigError> {
        DdsConfig::new(domain_id, DiscoveryRange::Localhost)
    }

    /// Reads `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY` and
    /// `ROS_STATIC_PEERS` from the process environment (range `SUBNET` when unset).
    pub fn from_env() -> Result<DdsConfig, DdsConfigError> {
        DdsConfig::from_vars(|name| std::env::var(name).ok())
    }

    /// [`DdsConfig::from_env`] with `default_range` when neither `ROS_AUTOMATIC_DISCOVERY_RANGE`
    /// nor `ROS_LOCALHOST_ONLY=1` sets a range (the demo walks on `LOCALHOST` by default).
    pub fn from_env_or(default_range: DiscoveryRange) -> Result<DdsConfig, DdsConfigError> {
        DdsConfig::from_vars_or(|name| std::env::var(name).ok(), default_range)
    }

    /// Reads the four variables through `var` (returns `None` when unset); range `SUBNET` when
    /// unset, as in `rcl`.
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<DdsConfig, DdsConfigError> {
        DdsConfig::from_vars_or(var, DiscoveryRange::Subnet)
    }

    /// Reads the four variables through `var`, with `default_range` when no range is set.
    /// Empty values count as unset, as in `rcl`. `ROS_LOCALHOST_ONLY=1` means `LOCALHOST`
    /// whatever `ROS_AUTOMATIC_DISCOVERY_RANGE` says, and then `ROS_STATIC_PEERS` is dropped
    /// (`rcl`'s rule); every variable is still validated.
    pub fn from_vars_or(
        var: impl Fn(&str) -> Option<String>,
        default_range: DiscoveryRange,
    ) -> Result<DdsConfig, DdsConfigError> {
        let set = |name: &str| {
            var(name)
                .map(|v| v.trim().to_owned())
                .filter(|v| !v.is_empty())
        };
        let domain_id = match set("ROS_DOMAIN_ID") {
            None => 0,
            Some(value) => match value.parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => {
                    return Err(DdsConfigError::DomainId {
                        value,
                        max: MAX_DOMAIN_ID,
                    })
                }
            },
        };
        let localhost_only = match set("ROS_LOCALHOST_ONLY").as_deref() {
            None | Some("0") => false,
            Some("1") => true,
            Some(other) => {
                return Err(DdsConfigError::LocalhostOnly {
                    value: other.to_owned(),
                })
            }
        };
        let requested = match set("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            None => None,
            Some(value) => Some(match value.to_ascii_uppercase().as_str() {
                "LOCALHOST" => DiscoveryRange::Localhost,
                "SUBNET" => DiscoveryRange::Subnet,
                "OFF" => DiscoveryRange::Off,
                "SYSTEM_DEFAULT" => DiscoveryRange::SystemDefault,
                _ => return Err(DdsConfigError::DiscoveryRange { value }),
            }),
        };
        let static_peers = match set("ROS_STATIC_PEERS") {
            None => 0,
            Some(value) => parse_static_peers(&value)?.len(),
        };
        let (discovery_range, static_peers) = if localhost_only {
            (DiscoveryRange::Localhost, 0)
        } else {
            (requested.unwrap_or(default_range), static_peers)
        };
        Ok(DdsConfig {
            domain_id,
            discovery_range,
            static_peers,
        })
    }
}

/// The entries of a `ROS_STATIC_PEERS` value: split at `;`, trimmed, empty entries skipped;
/// each must be an IPv4 or IPv6 address or a host name (RFC 1123 labels of letters, digits and
/// `-`, at most [`MAX_STATIC_PEER_LENGTH`] characters).
pub fn parse_static_peers(value: &str) -> Result<Vec<String>, DdsConfigError> {
    let mut peers = Vec::new();
    for entry in value.split(';').map(str::trim).filter(|e| !e.is_empty()) {
        if entry.parse::<IpAddr>().is_err() && !is_host_name(entry) {
            return Err(DdsConfigError::StaticPeer {
                value: value.to_owned(),
                peer: entry.to_owned(),
            });
        }
        peers.push(entry.to_owned());
    }
    Ok(peers)
}

/// True for an RFC 1123 host name: dot-separated labels of 1–63 ASCII letters, digits and `-`
/// (not first or last), at most [`MAX_STATIC_PEER_LENGTH`] characters, one trailing dot allowed,
/// and not all digits and dots (that would be a malformed IPv4 address).
fn is_host_name(name: &str) -> bool {
    let name = name.strip_suffix('.').unwrap_or(name);
    if name.is_empty() || name.len() > MAX_STATIC_PEER_LENGTH {
        return false;
    }
    if name.bytes().all(|b| b.is_ascii_digit() || b == b'.') {
        return false;
    }
    name.split('.').all(|label| {
        !label.is_empty()
            && label.len() <= 63
            && !label.starts_with('-')
            && !label.ends_with('-')
            && label
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b == b'-')
    })
}

/// Builds the RustDDS participant for `config` (domain and discovery range, see the module
/// documentation) and wraps it in a `ros2-client` context. Static peers are not supported by
/// RustDDS: when `config` has any, a warning says they are ignored. Drop every node and then
/// the context on shutdown, so that peers see the participant leave at once instead of after
/// its lease (~50 s).
pub fn dds_context(config: &DdsConfig) -> Result<Context, ContextError> {
    if config.static_peers > 0 {
        log::warn!(
            "ROS_STATIC_PEERS lists {} peer(s); they are ignored: RustDDS 0.15 cannot send \
             discovery to static peers, so this participant finds only what range {} reaches \
             (list this host in the other side's static peers instead)",
            config.static_peers,
            config.discovery_range
        );
    }
    let builder = DomainParticipantBuilder::new(config.domain_id);
    let builder = match config.discovery_range {
        DiscoveryRange::Subnet | DiscoveryRange::SystemDefault => builder,
        DiscoveryRange::Localhost => builder.with_only_networks([LOOPBACK]),
        DiscoveryRange::Off => builder
            .with_only_networks(std::iter::empty::<IpAddr>())
            .same_host_loopback(false),
    };
    log::debug!(
        "DDS participant on domain {} with discovery range {}",
        config.domain_id,
        config.discovery_range
    );
    let participant = builder.build().map_err(|e| ContextError::Participant {
        domain_id: config.domain_id,
        message: e.to_string(),
    })?;
    Context::from_domain_participant(participant).map_err(|e| ContextError::Context {
        domain_id: config.domain_id,
        message: e.to_string(),
    })
}

/// Creates the node `namespace`/`name` (namespace absolute, e.g. `/`) on `context`, with
/// rosout logging and `ros2-client`'s parameter services off (for the tools and test nodes;
/// the node and the mock estimator use [`new_node_with`]).
pub fn new_node(context: &Context, namespace: &str, name: &str) -> Result<Node, ContextError> {
    let options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(false);
    new_node_with(context, namespace, name, options)
}

/// Creates the node `namespace`/`name` (namespace absolute) on `context` with `options` (the
/// node and the mock estimator: rosout on, ros2-client's parameter services off, served by
/// [`crate::ros::param_server`] instead).
pub fn new_node_with(
    context: &Context,
    namespace: &str,
    name: &str,
    options: NodeOptions,
) -> Result<Node, ContextError> {
    let node_error = |message: String| ContextError::Node {
        namespace: namespace.to_owned(),
        name: name.to_owned(),
        message,
    };
    let node_name = NodeName::new(namespace, name).map_err(|e| node_error(format!("{e:?}")))?;
    context
        .new_node(node_name, options)
        .map_err(|e| node_error(format!("{e:?}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn cfg(vars: &[(&str, &str)]) -> Result<DdsConfig, DdsConfigError> {
        let map: HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
            .collect();
        DdsConfig::from_vars(|k| map.get(k).cloned())
    }

    #[test]
    fn domain_id_defaults_to_zero_and_is_range_checked() {
        assert_eq!(cfg(&[]).unwrap().domain_id, 0);
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", " 42 ")]).unwrap().domain_id, 42);
        assert_eq!(cfg(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            assert_eq!(
                cfg(&[("ROS_DOMAIN_ID", bad)]),
                Err(DdsConfigError::DomainId {
                    value: bad.to_owned(),
                    max: 232
                })
            );
        }
        assert!(DdsConfig::loopback(233).is_err());
        assert_eq!(DdsConfig::loopback(7).unwrap().domain_id, 7);
        assert_eq!(
            DdsConfig::loopback(7).unwrap().discovery_range,
            DiscoveryRange::Localhost
        );
    }

    #[test]
    fn discovery_range_from_either_variable() {
        let range = |vars: &[(&str, &str)]| cfg(vars).unwrap().discovery_range;
        // Unset or empty: SUBNET, as in rcl.
        assert_eq!(range(&[]), DiscoveryRange::Subnet);
        assert_eq!(
            range(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", " ")]),
            DiscoveryRange::Subnet
        );
        for (value, expected) in [
            ("SUBNET", DiscoveryRange::Subnet),
            ("localhost", DiscoveryRange::Localhost),
            ("OFF", DiscoveryRange::Off),
            ("SYSTEM_DEFAULT", DiscoveryRange::SystemDefault),
        ] {
            assert_eq!(range(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", value)]), expected);
            assert_eq!(expected.as_str(), value.to_ascii_uppercase());
        }
        assert_eq!(
            range(&[("ROS_LOCALHOST_ONLY", "1")]),
            DiscoveryRange::Localhost
        );
        assert_eq!(
            range(&[("ROS_LOCALHOST_ONLY", "0")]),
            DiscoveryRange::Subnet
        );
        // ROS_LOCALHOST_ONLY=1 prevails over the Iron variable and drops static peers (rcl).
        let both = cfg(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
            ("ROS_STATIC_PEERS", "192.0.2.1"),
        ])
        .unwrap();
        assert_eq!(both.discovery_range, DiscoveryRange::Localhost);
        assert_eq!(both.static_peers, 0);
        assert!(matches!(
            cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]),
            Err(DdsConfigError::DiscoveryRange { .. })
        ));
        assert!(matches!(
            cfg(&[("ROS_LOCALHOST_ONLY", "yes")]),
            Err(DdsConfigError::LocalhostOnly { .. })
        ));
    }

    #[test]
    fn a_default_range_applies_only_when_no_variable_sets_one() {
        let with = |vars: &[(&str, &str)]| {
            let map: HashMap<String, String> = vars
                .iter()
                .map(|(k, v)| ((*k).to_owned(), (*v).to_owned()))
                .collect();
            DdsConfig::from_vars_or(|k| map.get(k).cloned(), DiscoveryRange::Localhost)
                .unwrap()
                .discovery_range
        };
        assert_eq!(with(&[]), DiscoveryRange::Localhost);
        assert_eq!(
            with(&[("ROS_LOCALHOST_ONLY", "0")]),
            DiscoveryRange::Localhost
        );
        assert_eq!(
            with(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")]),
            DiscoveryRange::Subnet
        );
        assert_eq!(
            with(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")]),
            DiscoveryRange::Off
        );
    }

    #[test]
    fn static_peers_are_parsed_and_validated() {
        assert_eq!(cfg(&[]).unwrap().static_peers, 0);
        assert_eq!(
            parse_static_peers(" 192.0.2.1; robot-2.local ;;fe80::1;localhost;").unwrap(),
            vec!["192.0.2.1", "robot-2.local", "fe80::1", "localhost"]
        );
        assert_eq!(
            cfg(&[("ROS_STATIC_PEERS", "192.0.2.1;robot")])
                .unwrap()
                .static_peers,
            2
        );
        assert_eq!(cfg(&[("ROS_STATIC_PEERS", " ; ")]).unwrap().static_peers, 0);
        for bad in [
            "192.0.2.1:7400",
            "192.0.2.300",
            "1.2.3",
            "-robot",
            "robot-",
            "ro bot",
            "robot..local",
            "robot,other",
            "http://robot",
        ] {
            let value = format!("192.0.2.1;{bad}");
            assert_eq!(
                cfg(&[("ROS_STATIC_PEERS", &value)]),
                Err(DdsConfigError::StaticPeer {
                    value: value.clone(),
                    peer: bad.to_owned()
                }),
                "{bad}"
            );
        }
        let long = format!("{}.x", vec!["a".repeat(63); 4].join("."));
        assert!(parse_static_peers(&long).is_err());
        assert!(parse_static_peers(&long[..255]).is_ok());
        let label_too_long = format!("{}.example", "a".repeat(64));
        assert!(parse_static_peers(&label_too_long).is_err());
    }
}
