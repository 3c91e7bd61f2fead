//! The six `rcl_interfaces` parameter services of a node (`list_parameters`,
//! `describe_parameters`, `get_parameters`, `get_parameter_types`, `set_parameters`,
//! `set_parameters_atomically`), answered from the node's declarations
//! ([`crate::ros::param_decl`]), and `/parameter_events` for every accepted change.
//!
//! # Why not ros2-client's own
//!
//! `ros2-client` 0.12 serves these services from its `Spinner` when the node is created with
//! `start_parameter_services(true)`, but its descriptors carry only the type (description
//! "(description missing, not implemented)", never `read_only`, no range), and it answers only
//! the request form of rmw_fastrtps. So the nodes create their node with the services off
//! and serve them here, on `ros2-client` [`Server`]s of the node (so `ros2 node info` lists
//! them), from their own thread, next to the node's `Spinner`.
//!
//! # Request forms
//!
//! The servers use `ServiceMapping::Enhanced`, the form rmw_fastrtps clients send (no header
//! in the payload; the request id travels as the DDS sample identity), and the reply carries
//! the related sample identity. rmw_cyclonedds clients instead prefix the payload with a
//! 16-byte header (their 64-bit client id and a 64-bit sequence number) and expect it back at
//! the start of the reply. [`Framed`] decodes both: every request of these services begins
//! with a sequence length, while a Cyclone request begins with the low half of a (random)
//! 64-bit client id, so a first word above [`MAX_ENHANCED_COUNT`] means a Cyclone header
//! (a Cyclone client id whose low 32 bits are at most 4096 would be misread: chance about
//! 1e-6 per client). The reply to a Cyclone request echoes its header.
//!
//! # Sets
//!
//! A set names declared parameters only, with their declared type (an integer for a double is
//! converted) inside their declared range; a read-only parameter is refused ("read-only: ...
//! set it at start"). Each accepted change is then offered to the executable's
//! [`ParamHandler`], which may refuse it with a reason; only then is the value stored and
//! announced on `/parameter_events`. `set_parameters` treats each parameter on its own;
//! `set_parameters_atomically` checks all and offers them to the handler as one batch, so
//! either all change or none.

use std::collections::BTreeMap;
use std::fmt;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ros2_client::builtin_interfaces::Time;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{
    Context, Message, Name, Node, Publisher, RmwRequestId, Server, ServiceMapping, ServiceTypeName,
};
use serde::de::{self, DeserializeOwned, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::args::ParamValue;
use super::param_decl::{self, ParamDecl};
use super::qos::reliable_subscription_qos;

/// The largest first word of a request read as a sequence length (the fastrtps form); above
/// it, the request is read as having a Cyclone header.
pub const MAX_ENHANCED_COUNT: u32 = 4096;

/// The 16-byte header rmw_cyclonedds puts before a request and expects before the reply: its
/// client id (as the two 32-bit words in wire order) and the request's sequence number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CycloneHeader {
    /// The client id, in the order the words were read.
    pub guid_words: [u32; 2],
    /// The request's sequence number.
    pub seq: i64,
}

/// A request or reply with the Cyclone header when the request had one.
#[derive(Clone, Debug)]
pub struct Framed<T> {
    /// The Cyclone header (`None`: the fastrtps form).
    pub header: Option<CycloneHeader>,
    /// The request or reply.
    pub body: T,
}

impl<T: Serialize> Serialize for Framed<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match &self.header {
            None => self.body.serialize(serializer),
            Some(h) => {
                let mut t = serializer.serialize_tuple(4)?;
                t.serialize_element(&h.guid_words[0])?;
                t.serialize_element(&h.guid_words[1])?;
                t.serialize_element(&h.seq)?;
                t.serialize_element(&self.body)?;
                t.end()
            }
        }
    }
}

/// A service request whose first field is a sequence: it can be read on from its length.
pub trait SeqFirst: Sized {
    /// The request, its first sequence having `count` elements, read from `seq` on.
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error>;
}

fn next<'de, T: Deserialize<'de>, A: SeqAccess<'de>>(seq: &mut A) -> Result<T, A::Error> {
    seq.next_element()?
        .ok_or_else(|| de::Error::custom("service request ended early"))
}

fn elements<'de, T: Deserialize<'de>, A: SeqAccess<'de>>(
    count: u32,
    seq: &mut A,
) -> Result<Vec<T>, A::Error> {
    (0..count).map(|_| next(seq)).collect()
}

impl SeqFirst for GetParametersRequest {
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error> {
        Ok(GetParametersRequest {
            names: elements(count, seq)?,
        })
    }
}

impl SeqFirst for GetParameterTypesRequest {
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error> {
        Ok(GetParameterTypesRequest {
            names: elements(count, seq)?,
        })
    }
}

impl SeqFirst for DescribeParametersRequest {
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error> {
        Ok(DescribeParametersRequest {
            names: elements(count, seq)?,
        })
    }
}

impl SeqFirst for ListParametersRequest {
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error> {
        let prefixes = elements(count, seq)?;
        Ok(ListParametersRequest {
            prefixes,
            depth: next(seq)?,
        })
    }
}

impl SeqFirst for SetParametersRequest {
    fn after_count<'de, A: SeqAccess<'de>>(count: u32, seq: &mut A) -> Result<Self, A::Error> {
        Ok(SetParametersRequest {
            parameter: elements(count, seq)?,
        })
    }
}

impl<'de, T: SeqFirst + DeserializeOwned> Deserialize<'de> for Framed<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct FramedVisitor<T>(PhantomData<T>);
        impl<'de, T: SeqFirst + DeserializeOwned> Visitor<'de> for FramedVisitor<T> {
            type Value = Framed<T>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a parameter service request, with or without a Cyclone header")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Framed<T>, A::Error> {
                let first: u32 = next(&mut seq)?;
                if first <= MAX_ENHANCED_COUNT {
                    return Ok(Framed {
                        header: None,
                        body: T::after_count(first, &mut seq)?,
                    });
                }
                let second: u32 = next(&mut seq)?;
                let number: i64 = next(&mut seq)?;
                Ok(Framed {
                    header: Some(CycloneHeader {
                        guid_words: [first, second],
                        seq: number,
                    }),
                    body: next(&mut seq)?,
                })
            }
        }
        deserializer.deserialize_tuple(usize::MAX, FramedVisitor(PhantomData))
    }
}

impl<T: SeqFirst + Serialize + DeserializeOwned> Message for Framed<T> {}

/// A reply: only ever serialized (the servers never read replies).
#[derive(Clone, Debug)]
pub struct Reply<T>(pub Framed<T>);

impl<T: Serialize> Serialize for Reply<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(serializer)
    }
}

impl<'de, T> Deserialize<'de> for Reply<T> {
    fn deserialize<D: Deserializer<'de>>(_deserializer: D) -> Result<Self, D::Error> {
        Err(de::Error::custom(
            "parameter service replies are not read here",
        ))
    }
}

impl<T: Serialize> Message for Reply<T> {}

/// Decides whether accepted parameter changes can take effect, and passes them on.
pub trait ParamHandler {
    /// `changes` (checked against the declarations, none read-only) would give `values`; pass
    /// them on and return `Ok`, or refuse with the reason (then nothing changes).
    fn apply(
        &mut self,
        changes: &[(&'static str, ParamValue)],
        values: &BTreeMap<&'static str, ParamValue>,
    ) -> Result<(), String>;
}

impl<F> ParamHandler for F
where
    F: FnMut(
        &[(&'static str, ParamValue)],
        &BTreeMap<&'static str, ParamValue>,
    ) -> Result<(), String>,
{
    fn apply(
        &mut self,
        changes: &[(&'static str, ParamValue)],
        values: &BTreeMap<&'static str, ParamValue>,
    ) -> Result<(), String> {
        self(changes, values)
    }
}

/// A handler for executables whose parameters are all read-only.
pub fn refuse_all(
    _changes: &[(&'static str, ParamValue)],
    _values: &BTreeMap<&'static str, ParamValue>,
) -> Result<(), String> {
    Err("no parameter can change while this node runs".to_owned())
}

fn to_raw(value: &ParamValue) -> raw::ParameterValue {
    let v = match value {
        ParamValue::Bool(b) => ros2_client::ParameterValue::Boolean(*b),
        ParamValue::Integer(i) => ros2_client::ParameterValue::Integer(*i),
        ParamValue::Double(x) => ros2_client::ParameterValue::Double(*x),
        ParamValue::String(s) => ros2_client::ParameterValue::String(s.clone()),
        ParamValue::BoolArray(v) => ros2_client::ParameterValue::BooleanArray(v.clone()),
        ParamValue::IntegerArray(v) => ros2_client::ParameterValue::IntegerArray(v.clone()),
        ParamValue::DoubleArray(v) => ros2_client::ParameterValue::DoubleArray(v.clone()),
        ParamValue::StringArray(v) => ros2_client::ParameterValue::StringArray(v.clone()),
    };
    v.into()
}

fn from_raw(value: &raw::ParameterValue) -> Result<ParamValue, String> {
    use ros2_client::ParameterValue as P;
    Ok(match P::from(value.clone()) {
        P::Boolean(b) => ParamValue::Bool(b),
        P::Integer(i) => ParamValue::Integer(i),
        P::Double(x) => ParamValue::Double(x),
        P::String(s) => ParamValue::String(s),
        P::BooleanArray(v) => ParamValue::BoolArray(v),
        P::IntegerArray(v) => ParamValue::IntegerArray(v),
        P::DoubleArray(v) => ParamValue::DoubleArray(v),
        P::StringArray(v) => ParamValue::StringArray(v),
        P::NotSet => return Err("declared parameters cannot be unset".to_owned()),
        P::ByteArray(_) => return Err("no parameter of this node is a byte[]".to_owned()),
    })
}

fn result(r: Result<(), String>) -> raw::SetParametersResult {
    match r {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// The parameter values of a node and the rules of the services, without DDS.
#[derive(Clone, Debug)]
pub struct ParamStore {
    decls: Vec<ParamDecl>,
    values: BTreeMap<&'static str, ParamValue>,
}

impl ParamStore {
    /// The store of `decls` with the values the node runs with (a declared name missing from
    /// `values` takes its default).
    pub fn new<D: AsRef<ParamDecl>>(
        decls: &[D],
        values: impl IntoIterator<Item = (&'static str, ParamValue)>,
    ) -> ParamStore {
        let decls = param_decl::decls(decls);
        let mut map: BTreeMap<&'static str, ParamValue> =
            decls.iter().map(|d| (d.name, d.default.value())).collect();
        for (name, value) in values {
            if map.contains_key(name) {
                map.insert(name, value);
            }
        }
        ParamStore { decls, values: map }
    }

    /// Every value, by name.
    pub fn values(&self) -> &BTreeMap<&'static str, ParamValue> {
        &self.values
    }

    /// `list_parameters`: the declared names equal to a prefix or under `prefix.` (all with no
    /// prefixes), within `depth` dot-separated levels (0: any).
    pub fn list(&self, prefixes: &[String], depth: u64) -> ListParametersResult {
        let levels = |s: &str| s.matches('.').count() as u64;
        let within = |rest: &str| depth == 0 || levels(rest) < depth;
        let mut out = ListParametersResult {
            names: Vec::new(),
            prefixes: Vec::new(),
        };
        for d in &self.decls {
            let name = d.name;
            let listed = if prefixes.is_empty() {
                within(name)
            } else {
                prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|r| r.strip_prefix('.'))
                            .is_some_and(|r| within(&format!(".{r}")))
                })
            };
            if listed {
                out.names.push(name.to_owned());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == ns) {
                        out.prefixes.push(ns.to_owned());
                    }
                }
            }
        }
        out
    }

    /// `get_parameters`: the values, `NOT_SET` for unknown names.
    pub fn get(&self, names: &[String]) -> Vec<raw::ParameterValue> {
        names
            .iter()
            .map(|n| match self.values.get(n.as_str()) {
                Some(v) => to_raw(v),
                None => ros2_client::ParameterValue::NotSet.into(),
            })
            .collect()
    }

    /// `get_parameter_types`: the declared types, `NOT_SET` (0) for unknown names.
    pub fn types(&self, names: &[String]) -> Vec<u8> {
        names
            .iter()
            .map(|n| {
                param_decl::find(&self.decls, n)
                    .map_or(raw::ParameterType::NOT_SET, |d| d.kind.ros_type())
            })
            .collect()
    }

    /// `describe_parameters`: the descriptors of the declarations; an unknown name gets a
    /// `NOT_SET` descriptor that says so.
    pub fn describe(&self, names: &[String]) -> Vec<raw::ParameterDescriptor> {
        names
            .iter()
            .map(|n| match param_decl::find(&self.decls, n) {
                Some(d) => d.descriptor(),
                None => raw::ParameterDescriptor {
                    name: n.clone(),
                    r#type: raw::ParameterType::NOT_SET,
                    description: "not a parameter of this node".to_owned(),
                    additional_constraints: String::new(),
                    read_only: true,
                    dynamic_typing: false,
                    floating_point_range: Vec::new(),
                    integer_range: Vec::new(),
                },
            })
            .collect()
    }

    /// One requested change checked against its declaration.
    fn check(&self, p: &raw::Parameter) -> Result<(&'static str, ParamValue), String> {
        let decl = param_decl::find(&self.decls, &p.name)
            .ok_or_else(|| format!("parameter {:?} is not declared by this node", p.name))?;
        if decl.read_only {
            return Err(format!(
                "parameter {} is read-only: a change cannot take effect while the node runs \
                 (set it at start: -p {}:=VALUE or a parameter file)",
                decl.name, decl.name
            ));
        }
        let value = from_raw(&p.value)?;
        let value = decl.check(&value).map_err(|e| e.to_string())?;
        Ok((decl.name, value))
    }

    fn offer(
        &mut self,
        changes: Vec<(&'static str, ParamValue)>,
        handler: &mut dyn ParamHandler,
    ) -> Result<Vec<(&'static str, ParamValue)>, String> {
        let mut after = self.values.clone();
        for (name, value) in &changes {
            after.insert(name, value.clone());
        }
        handler.apply(&changes, &after)?;
        self.values = after;
        Ok(changes)
    }

    /// `set_parameters`: each parameter on its own; returns the results and what changed.
    pub fn set(
        &mut self,
        params: &[raw::Parameter],
        handler: &mut dyn ParamHandler,
    ) -> (
        Vec<raw::SetParametersResult>,
        Vec<(&'static str, ParamValue)>,
    ) {
        let mut changed = Vec::new();
        let results = params
            .iter()
            .map(|p| {
                let r = self
                    .check(p)
                    .and_then(|change| self.offer(vec![change], handler));
                result(r.map(|mut c| changed.append(&mut c)))
            })
            .collect();
        (results, changed)
    }

    /// `set_parameters_atomically`: all or nothing; returns the result and what changed.
    pub fn set_atomically(
        &mut self,
        params: &[raw::Parameter],
        handler: &mut dyn ParamHandler,
    ) -> (raw::SetParametersResult, Vec<(&'static str, ParamValue)>) {
        let changes: Result<Vec<_>, String> = params.iter().map(|p| self.check(p)).collect();
        match changes.and_then(|c| self.offer(c, handler)) {
            Ok(changed) => (result(Ok(())), changed),
            Err(reason) => (result(Err(reason)), Vec::new()),
        }
    }
}

/// A parameter service or `/parameter_events` could not be created.
#[derive(Debug, thiserror::Error)]
#[error("cannot create the parameter services of {node}: {message}")]
pub struct ParamServerError {
    /// The node's fully qualified name.
    pub node: String,
    /// Why.
    pub message: String,
}

type ServerOf<Req, Resp> = Server<Framed<Req>, Reply<Resp>>;

/// The six parameter services of one node and its `/parameter_events` publisher.
pub struct ParamServer {
    fqn: String,
    store: ParamStore,
    list: ServerOf<ListParametersRequest, ListParametersResponse>,
    describe: ServerOf<DescribeParametersRequest, DescribeParametersResponse>,
    get: ServerOf<GetParametersRequest, GetParametersResponse>,
    types: ServerOf<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: ServerOf<SetParametersRequest, SetParametersResponse>,
    set_atomically: ServerOf<SetParametersRequest, SetParametersAtomicallyResponse>,
    events: Publisher<raw::ParameterEvent>,
}

impl fmt::Debug for ParamServer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParamServer")
            .field("node", &self.fqn)
            .field("store", &self.store)
            .finish_non_exhaustive()
    }
}

enum Request {
    List(RmwRequestId, Framed<ListParametersRequest>),
    Describe(RmwRequestId, Framed<DescribeParametersRequest>),
    Get(RmwRequestId, Framed<GetParametersRequest>),
    Types(RmwRequestId, Framed<GetParameterTypesRequest>),
    Set(RmwRequestId, Framed<SetParametersRequest>),
    SetAtomically(RmwRequestId, Framed<SetParametersRequest>),
    Undecodable(&'static str, String),
    Idle,
}

/// How often [`ParamServer::serve`] looks at its stop flag while no request arrives.
const IDLE: Duration = Duration::from_millis(50);

fn reply<T>(request: Option<CycloneHeader>, body: T) -> Reply<T> {
    Reply(Framed {
        header: request,
        body,
    })
}

impl ParamServer {
    /// Creates the services on `node` (created with `start_parameter_services(false)`) and
    /// the `/parameter_events` publisher, serving `store`.
    pub fn create(
        node: &mut Node,
        context: &Context,
        store: ParamStore,
    ) -> Result<ParamServer, ParamServerError> {
        let fqn = node.fully_qualified_name();
        let error = |message: String| ParamServerError {
            node: fqn.clone(),
            message,
        };
        let qos = reliable_subscription_qos();
        macro_rules! server {
            ($service:literal, $type:literal) => {{
                let name = Name::new(&fqn, $service).map_err(|e| error(format!("{e:?}")))?;
                node.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $type),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| error(format!("{}: {e}", $service)))?
            }};
        }
        let list = server!("list_parameters", "ListParameters");
        let describe = server!("describe_parameters", "DescribeParameters");
        let get = server!("get_parameters", "GetParameters");
        let types = server!("get_parameter_types", "GetParameterTypes");
        let set = server!("set_parameters", "SetParameters");
        let set_atomically = server!("set_parameters_atomically", "SetParametersAtomically");
        let events = node
            .create_publisher(&context.get_parameter_events_topic(), None)
            .map_err(|e| error(format!("/parameter_events: {e}")))?;
        Ok(ParamServer {
            fqn,
            store,
            list,
            describe,
            get,
            types,
            set,
            set_atomically,
            events,
        })
    }

    /// The values served.
    pub fn store(&self) -> &ParamStore {
        &self.store
    }

    async fn next_request(&self) -> Request {
        use smol::future::or;
        macro_rules! take {
            ($server:expr, $variant:ident, $what:literal) => {
                async {
                    match $server.async_receive_request().await {
                        Ok((id, r)) => Request::$variant(id, r),
                        Err(e) => Request::Undecodable($what, e.to_string()),
                    }
                }
            };
        }
        let idle = async {
            smol::Timer::after(IDLE).await;
            Request::Idle
        };
        or(
            or(
                or(
                    take!(self.list, List, "list_parameters"),
                    take!(self.describe, Describe, "describe_parameters"),
                ),
                or(
                    take!(self.get, Get, "get_parameters"),
                    take!(self.types, Types, "get_parameter_types"),
                ),
            ),
            or(
                or(
                    take!(self.set, Set, "set_parameters"),
                    take!(
                        self.set_atomically,
                        SetAtomically,
                        "set_parameters_atomically"
                    ),
                ),
                idle,
            ),
        )
        .await
    }

    fn publish_changes(&self, changed: &[(&'static str, ParamValue)]) {
        if changed.is_empty() {
            return;
        }
        let event = raw::ParameterEvent {
            stamp: Time::now(),
            node: self.fqn.clone(),
            new_parameters: Vec::new(),
            changed_parameters: changed
                .iter()
                .map(|(name, value)| raw::Parameter {
                    name: (*name).to_owned(),
                    value: to_raw(value),
                })
                .collect(),
            deleted_parameters: Vec::new(),
        };
        if let Err(e) = self.events.publish(event) {
            log::warn!("{}: parameter event not sent: {e:?}", self.fqn);
        }
    }

    /// Answers requests until `stop` is set (looked at every 50 ms), offering accepted sets
    /// to `handler`.
    pub async fn serve(&mut self, handler: &mut dyn ParamHandler, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            let request = self.next_request().await;
            let sent = match request {
                Request::Idle => Ok(()),
                Request::Undecodable(service, e) => {
                    log::warn!("{}: undecodable {service} request: {e}", self.fqn);
                    Ok(())
                }
                Request::List(id, r) => {
                    let result = self.store.list(&r.body.prefixes, r.body.depth);
                    let body = ListParametersResponse { result };
                    self.list
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
                Request::Describe(id, r) => {
                    let values = self.store.describe(&r.body.names);
                    let body = DescribeParametersResponse { values };
                    self.describe
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
                Request::Get(id, r) => {
                    let values = self.store.get(&r.body.names);
                    let body = GetParametersResponse { values };
                    self.get
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
                Request::Types(id, r) => {
                    let values = self.store.types(&r.body.names);
                    let body = GetParameterTypesResponse { values };
                    self.types
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
                Request::Set(id, r) => {
                    let (results, changed) = self.store.set(&r.body.parameter, handler);
                    for (p, res) in r.body.parameter.iter().zip(&results) {
                        log_set(&self.fqn, &p.name, res);
                    }
                    self.publish_changes(&changed);
                    let body = SetParametersResponse { results };
                    self.set
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
                Request::SetAtomically(id, r) => {
                    let (result, changed) = self.store.set_atomically(&r.body.parameter, handler);
                    let names: Vec<&str> =
                        r.body.parameter.iter().map(|p| p.name.as_str()).collect();
                    log_set(&self.fqn, &names.join(", "), &result);
                    self.publish_changes(&changed);
                    let body = SetParametersAtomicallyResponse { result };
                    self.set_atomically
                        .async_send_response(id, reply(r.header, body))
                        .await
                }
            };
            if let Err(e) = sent {
                log::warn!("{}: parameter service reply not sent: {e}", self.fqn);
            }
        }
    }
}

/// Runs `spinner` (ros2-client's background task of the node: discovery, graph) and serves
/// `params` until `stop` is set; blocks the calling thread (the node's service thread).
pub fn serve_with_spinner(
    spinner: ros2_client::Spinner,
    params: &mut ParamServer,
    handler: &mut dyn ParamHandler,
    stop: &AtomicBool,
) {
    smol::block_on(async {
        let spin = async {
            if let Err(e) = spinner.spin().await {
                log::warn!("the node's spinner stopped: {e}");
            }
            std::future::pending::<()>().await;
        };
        smol::future::or(params.serve(handler, stop), spin).await;
    });
}

fn log_set(node: &str, names: &str, result: &raw::SetParametersResult) {
    if result.successful {
        log::info!("{node}: parameter {names} set");
    } else {
        log::warn!("{node}: parameter {names} refused: {}", result.reason);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::param_decl::{DefaultValue, Length, ParamKind, Range};
    use rustdds::RepresentationIdentifier;

    const DECLS: &[ParamDecl] = &[
        ParamDecl {
            name: "gain",
            kind: ParamKind::Double,
            unit: "1/s",
            default: DefaultValue::Double(4.0),
            range: Range::Double {
                min: 0.1,
                max: 10.0,
            },
            length: Length::Any,
            description: "a gain",
            read_only: false,
            from_robot: false,
        },
        ParamDecl {
            name: "rate",
            kind: ParamKind::Double,
            unit: "Hz",
            default: DefaultValue::Double(1000.0),
            range: Range::Any,
            length: Length::Any,
            description: "fixed",
            read_only: true,
            from_robot: false,
        },
    ];

    fn param(name: &str, value: ros2_client::ParameterValue) -> raw::Parameter {
        raw::Parameter {
            name: name.to_owned(),
            value: value.into(),
        }
    }

    #[test]
    fn sets_follow_the_declarations_and_the_handler() {
        use ros2_client::ParameterValue as P;
        let mut store = ParamStore::new(DECLS, []);
        let mut accept =
            |_: &[(&'static str, ParamValue)], _: &BTreeMap<&'static str, ParamValue>| Ok(());
        let (results, changed) = store.set(
            &[
                param("gain", P::Integer(2)),
                param("rate", P::Double(10.0)),
                param("nope", P::Double(1.0)),
                param("gain", P::Double(50.0)),
                param("gain", P::String("x".into())),
            ],
            &mut accept,
        );
        let ok: Vec<bool> = results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, [true, false, false, false, false]);
        assert!(
            results[1].reason.contains("read-only"),
            "{}",
            results[1].reason
        );
        assert!(
            results[3].reason.contains("[0.1, 10.0]"),
            "{}",
            results[3].reason
        );
        assert_eq!(changed, [("gain", ParamValue::Double(2.0))]);
        assert_eq!(store.values()["gain"], ParamValue::Double(2.0));

        // Atomically: one bad parameter changes nothing; a refusing handler changes nothing.
        let (r, changed) = store.set_atomically(
            &[param("gain", P::Double(3.0)), param("rate", P::Double(1.0))],
            &mut accept,
        );
        assert!(!r.successful && changed.is_empty());
        let mut refuse = |_: &[(&'static str, ParamValue)],
                          _: &BTreeMap<&'static str, ParamValue>| {
            Err("loop busy".to_owned())
        };
        let (r, _) = store.set_atomically(&[param("gain", P::Double(3.0))], &mut refuse);
        assert_eq!((r.successful, r.reason.as_str()), (false, "loop busy"));
        assert_eq!(store.values()["gain"], ParamValue::Double(2.0));
        let (r, changed) = store.set_atomically(&[param("gain", P::Double(3.0))], &mut accept);
        assert!(r.successful);
        assert_eq!(changed.len(), 1);
        assert_eq!(store.get(&["gain".into(), "x".into()])[1].ptype, 0);
        assert_eq!(store.types(&["rate".into()]), [raw::ParameterType::DOUBLE]);
        assert_eq!(store.list(&[], 0).names, ["gain", "rate"]);
        assert!(store.describe(&["rate".into()])[0].read_only);
    }

    fn encode<T: Serialize>(value: &T) -> Vec<u8> {
        let mut out = Vec::new();
        rustdds::serialization::to_writer_with_rep_id(
            &mut out,
            value,
            RepresentationIdentifier::CDR_LE,
        )
        .unwrap();
        out
    }

    fn decode<T: SeqFirst + DeserializeOwned>(bytes: &[u8]) -> Framed<T> {
        rustdds::serialization::deserialize_from_cdr_with_rep_id::<Framed<T>>(
            bytes,
            RepresentationIdentifier::CDR_LE,
        )
        .unwrap()
        .0
    }

    #[test]
    fn both_request_forms_are_read_and_cyclone_replies_echo_the_header() {
        let plain = GetParametersRequest {
            names: vec!["k_xi".into(), "mass".into(), "rate".into()],
        };
        let r: Framed<GetParametersRequest> = decode(&encode(&plain));
        assert_eq!(r.header, None);
        assert_eq!(r.body.names, plain.names);

        let header = CycloneHeader {
            guid_words: [0x9e37_79b9, 0x7f4a_7c15],
            seq: 7,
        };
        let cyclone = Framed {
            header: Some(header),
            body: plain.clone(),
        };
        let bytes = encode(&cyclone);
        assert_eq!(bytes.len(), encode(&plain).len() + 16);
        let r: Framed<GetParametersRequest> = decode(&bytes);
        assert_eq!(r.header, Some(header));
        assert_eq!(r.body.names, plain.names);

        let list = ListParametersRequest {
            prefixes: vec![],
            depth: 3,
        };
        let r: Framed<ListParametersRequest> = decode(&encode(&list));
        assert_eq!((r.header, r.body.depth), (None, 3));
        let r: Framed<ListParametersRequest> = decode(&encode(&Framed {
            header: Some(header),
            body: list,
        }));
        assert_eq!((r.header, r.body.depth), (Some(header), 3));

        // The reply to a Cyclone request starts with its header.
        let body = GetParameterTypesResponse { values: vec![3] };
        let out = encode(&reply(Some(header), body.clone()));
        let mut expected = Vec::new();
        expected.extend_from_slice(&header.guid_words[0].to_le_bytes());
        expected.extend_from_slice(&header.guid_words[1].to_le_bytes());
        expected.extend_from_slice(&7i64.to_le_bytes());
        assert_eq!(&out[..16], &expected[..]);
        assert_eq!(&out[16..], &encode(&body)[..]);
    }
}
