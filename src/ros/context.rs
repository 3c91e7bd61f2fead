//! The DDS context: domain id and discovery range from the ROS 2 environment variables, and a
//! participant that is always restricted to the loopback interface.
//!
//! ros2-client's default context constructor ignores `ROS_DOMAIN_ID` and sends discovery multicast out of
//! every interface, so it is never used. [`loopback_context`] builds the participant with
//! `DomainParticipantBuilder::with_only_networks([127.0.0.1])`: only the loopback interface is
//! used for multicast and advertised in discovery, and RustDDS also unicasts its discovery to
//! 127.0.0.1, so participants on one machine find each other with or without loopback multicast.
//! RustDDS 0.15 still binds its listening sockets to 0.0.0.0: a remote peer that unicasts to
//! this machine's DDS ports could be discovered and answered. The project's tests therefore run
//! in a network namespace with only `lo` (`scripts/test-all` as root, and CI).
//!
//! This crate builds loopback participants only (all its tests, demos and benchmarks stay on
//! 127.0.0.0/8). `ROS_AUTOMATIC_DISCOVERY_RANGE` and `ROS_LOCALHOST_ONLY` are read and validated
//! so that a malformed environment is an error; a request for a wider range (`SUBNET`,
//! `SYSTEM_DEFAULT`) is reported by [`DdsConfig::wider_range_requested`] and logged, and the
//! participant stays on loopback.

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::{Context, Node, NodeName, NodeOptions};
use rustdds::DomainParticipantBuilder;

/// Largest ROS 2 domain id accepted (ROS 2 "About Domain ID": 0..=232 keeps every participant's
/// ports below 65535 on Linux).
pub const MAX_DOMAIN_ID: u16 = 232;

/// The only address a participant of this crate uses for discovery and user traffic.
pub const LOOPBACK: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

/// `ROS_AUTOMATIC_DISCOVERY_RANGE` (ROS 2 Iron and later).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Variable unset or empty: the middleware's default.
    SystemDefault,
    /// `LOCALHOST`: only peers on this machine.
    Localhost,
    /// `SUBNET`: peers on the local subnet.
    Subnet,
    /// `OFF`: no automatic discovery.
    Off,
}

/// The DDS settings read from the environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DdsConfig {
    /// DDS domain id, 0..=[`MAX_DOMAIN_ID`] (`ROS_DOMAIN_ID`, default 0).
    pub domain_id: u16,
    /// Requested discovery range (`ROS_AUTOMATIC_DISCOVERY_RANGE`, or `Localhost` when
    /// `ROS_LOCALHOST_ONLY=1`).
    pub discovery_range: DiscoveryRange,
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
    /// The configuration for an explicit domain with loopback discovery (tests and demos).
    pub fn loopback(domain_id: u16) -> Result<DdsConfig, DdsConfigError> {
        if domain_id > MAX_DOMAIN_ID {
            return Err(DdsConfigError::DomainId {
                value: domain_id.to_string(),
                max: MAX_DOMAIN_ID,
            });
        }
        Ok(DdsConfig {
            domain_id,
            discovery_range: DiscoveryRange::Localhost,
        })
    }

    /// Reads `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE` and `ROS_LOCALHOST_ONLY` from the
    /// process environment.
    pub fn from_env() -> Result<DdsConfig, DdsConfigError> {
        DdsConfig::from_vars(|name| std::env::var(name).ok())
    }

    /// Reads the three variables through `var` (returns `None` when unset). Empty values count
    /// as unset, as in `rcl`. `ROS_AUTOMATIC_DISCOVERY_RANGE` wins over `ROS_LOCALHOST_ONLY`
    /// when both are set (Iron semantics).
    pub fn from_vars(var: impl Fn(&str) -> Option<String>) -> Result<DdsConfig, DdsConfigError> {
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
        let discovery_range = match set("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            None if localhost_only => DiscoveryRange::Localhost,
            None => DiscoveryRange::SystemDefault,
            Some(value) => match value.to_ascii_uppercase().as_str() {
                "LOCALHOST" => DiscoveryRange::Localhost,
                "SUBNET" => DiscoveryRange::Subnet,
                "OFF" => DiscoveryRange::Off,
                "SYSTEM_DEFAULT" => DiscoveryRange::SystemDefault,
                _ => return Err(DdsConfigError::DiscoveryRange { value }),
            },
        };
        Ok(DdsConfig {
            domain_id,
            discovery_range,
        })
    }

    /// True when the environment asks for discovery beyond this machine, which this crate does
    /// not do (its participants stay on loopback).
    pub fn wider_range_requested(&self) -> bool {
        matches!(
            self.discovery_range,
            DiscoveryRange::Subnet | DiscoveryRange::SystemDefault
        )
    }
}

/// Builds a RustDDS participant on `config.domain_id` restricted to 127.0.0.1 and wraps it in
/// a `ros2-client` context. Drop every node and then the context on shutdown, so that peers
/// see the participant leave at once instead of after its lease (~50 s).
pub fn loopback_context(config: &DdsConfig) -> Result<Context, ContextError> {
    if config.wider_range_requested() {
        log::warn!(
            "discovery range {:?} requested; dcm_walking participants stay on loopback (127.0.0.1)",
            config.discovery_range
        );
    }
    if config.discovery_range == DiscoveryRange::Off {
        log::warn!(
            "ROS_AUTOMATIC_DISCOVERY_RANGE=OFF: RustDDS has no switch for it; discovering on loopback only"
        );
    }
    let participant = DomainParticipantBuilder::new(config.domain_id)
        .with_only_networks([LOOPBACK])
        .build()
        .map_err(|e| ContextError::Participant {
            domain_id: config.domain_id,
            message: e.to_string(),
        })?;
    Context::from_domain_participant(participant).map_err(|e| ContextError::Context {
        domain_id: config.domain_id,
        message: e.to_string(),
    })
}

/// Creates the node `namespace`/`name` (namespace absolute, e.g. `/`) on `context`, with
/// rosout logging off (nothing here logs to `/rosout`) and `ros2-client`'s parameter services
/// only if `parameter_services` (they need the node's `Spinner` to run).
pub fn new_node(
    context: &Context,
    namespace: &str,
    name: &str,
    parameter_services: bool,
) -> Result<Node, ContextError> {
    let node_error = |message: String| ContextError::Node {
        namespace: namespace.to_owned(),
        name: name.to_owned(),
        message,
    };
    let node_name = NodeName::new(namespace, name).map_err(|e| node_error(format!("{e:?}")))?;
    let options = NodeOptions::new()
        .enable_rosout(false)
        .start_parameter_services(parameter_services);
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
    }

    #[test]
    fn discovery_range_from_either_variable() {
        assert_eq!(
            cfg(&[]).unwrap().discovery_range,
            DiscoveryRange::SystemDefault
        );
        assert_eq!(
            cfg(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().discovery_range,
            DiscoveryRange::Localhost
        );
        assert_eq!(
            cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")])
                .unwrap()
                .discovery_range,
            DiscoveryRange::Localhost
        );
        // The Iron variable wins over the deprecated one.
        let both = cfg(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        ])
        .unwrap();
        assert_eq!(both.discovery_range, DiscoveryRange::Subnet);
        assert!(both.wider_range_requested());
        assert!(!cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "OFF")])
            .unwrap()
            .wider_range_requested());
        assert!(matches!(
            cfg(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]),
            Err(DdsConfigError::DiscoveryRange { .. })
        ));
        assert!(matches!(
            cfg(&[("ROS_LOCALHOST_ONLY", "yes")]),
            Err(DdsConfigError::LocalhostOnly { .. })
        ));
    }
}
