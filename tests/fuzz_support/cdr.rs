//! The node's CDR decoding, without DDS: what `ros2-client` (on RustDDS) does with the serialized
//! payload of a DATA submessage, and the encoding the harnesses compare against.
//!
//! A serialized payload is a 4-byte encapsulation header (representation identifier, 2 bytes,
//! then 2 option bytes the receiver ignores) followed by the CDR body. RustDDS
//! ([`SerializedPayload::from_bytes`]) drops payloads shorter than the header; a subscription
//! (`SimpleDataReaderCdr<M>`, the reader of `ros2_client::Subscription<M>`) then accepts the
//! representations [`CDRDeserializerAdapter`] lists and decodes the body with it; a service
//! server (`ros2_client::Server`, `ServiceMapping::Enhanced`) accepts CDR_BE and CDR_LE and
//! decodes the body with [`deserialize_from_cdr_with_rep_id`].

use rustdds::bytes::Bytes;
use rustdds::no_key::DeserializerAdapter;
use rustdds::serialization::{
    deserialize_from_cdr_with_rep_id, to_writer_with_rep_id, CDRDeserializerAdapter,
};
use rustdds::{RepresentationIdentifier, SerializedPayload};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The representations a `ros2_client::Server` reads (its `ServiceDeserializerAdapter`).
pub const SERVICE_REPRESENTATIONS: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_BE,
    RepresentationIdentifier::CDR_LE,
];

/// A reader's decoder: a payload to the value and the representation it was in.
pub type Decoder<T> = fn(&[u8]) -> Result<(T, RepresentationIdentifier), Undecodable>;

/// Why the node drops a payload before or while decoding it.
#[derive(Debug)]
pub enum Undecodable {
    /// Shorter than the encapsulation header: RustDDS discards the submessage.
    TooShort,
    /// A representation identifier the reader does not accept.
    Representation([u8; 2]),
    /// The CDR body does not decode into the type.
    Body(rustdds::serialization::Error),
}

fn payload(data: &[u8]) -> Result<SerializedPayload, Undecodable> {
    SerializedPayload::from_bytes(&Bytes::copy_from_slice(data)).map_err(|_| Undecodable::TooShort)
}

/// `data` as the payload of a sample on a topic of `M`, decoded as the node's subscription
/// decodes it; with the representation it was in.
pub fn decode_topic<M: DeserializeOwned + 'static>(
    data: &[u8],
) -> Result<(M, RepresentationIdentifier), Undecodable> {
    let payload = payload(data)?;
    let rep = payload.representation_identifier;
    if !<CDRDeserializerAdapter<M> as DeserializerAdapter<M>>::supported_encodings().contains(&rep)
    {
        return Err(Undecodable::Representation(rep.to_bytes()));
    }
    let message =
        <CDRDeserializerAdapter<M> as DeserializerAdapter<M>>::from_bytes(&payload.value, rep)
            .map_err(Undecodable::Body)?;
    Ok((message, rep))
}

/// `data` as the payload of a request to a service with request type `R`, decoded as the
/// node's `ros2_client::Server` (Enhanced mapping) decodes it; with its representation.
pub fn decode_request<R: DeserializeOwned>(
    data: &[u8],
) -> Result<(R, RepresentationIdentifier), Undecodable> {
    let payload = payload(data)?;
    let rep = payload.representation_identifier;
    if !SERVICE_REPRESENTATIONS.contains(&rep) {
        return Err(Undecodable::Representation(rep.to_bytes()));
    }
    let (request, _) =
        deserialize_from_cdr_with_rep_id::<R>(&payload.value, rep).map_err(Undecodable::Body)?;
    Ok((request, rep))
}

/// The CDR body of `value` in representation `rep` (no header).
pub fn encode_body<T: Serialize>(value: &T, rep: RepresentationIdentifier) -> Vec<u8> {
    let mut out = Vec::new();
    to_writer_with_rep_id(&mut out, value, rep)
        .unwrap_or_else(|e| panic!("a decoded value does not encode again: {e}"));
    out
}

/// The serialized payload (header and body) of `value` in representation `rep`, as a
/// publisher sends it.
pub fn encode<T: Serialize>(value: &T, rep: RepresentationIdentifier) -> Vec<u8> {
    let mut out = Vec::from(rep.to_bytes());
    out.extend_from_slice(&[0, 0]);
    out.extend(encode_body(value, rep));
    out
}

/// The number of body bytes the CDR decoder reads for one `T` at the start of the payload
/// `data` (whose header must be valid for `T`).
fn consumed<T: DeserializeOwned>(data: &[u8], rep: RepresentationIdentifier) -> usize {
    let body = data.get(4..).unwrap_or_default();
    match deserialize_from_cdr_with_rep_id::<T>(body, rep) {
        Ok((_, n)) => n,
        Err(e) => panic!("a payload the reader decoded fails the plain decoder: {e}"),
    }
}

/// Checks that a value `decoded` (from some payload in representation `rep`) is what its
/// encoding describes: the encoding decodes (with the reader's `decode`, topic or service) to
/// a value that encodes to the same bytes (bitwise, so NaN fields compare too), and the
/// decoder reads exactly the whole of that encoding (encoder and decoder agree on every
/// alignment and length).
///
/// The input itself is not compared with the encoding: besides padding and trailing bytes,
/// the decoder (`cdr-encoding` 0.11) also accepts non-canonical forms, such as a string of
/// length 0 (without its NUL), read as the empty string and written back with length 1.
pub fn assert_round_trip<T: Serialize + DeserializeOwned>(
    decoded: &T,
    rep: RepresentationIdentifier,
    decode: Decoder<T>,
) {
    let bytes = encode(decoded, rep);
    let (again, rep_again) = decode(&bytes)
        .unwrap_or_else(|e| panic!("the encoding of a decoded value does not decode: {e:?}"));
    assert_eq!(rep_again, rep);
    assert_eq!(
        encode(&again, rep),
        bytes,
        "decode → encode → decode → encode changed the bytes"
    );
    assert_eq!(
        consumed::<T>(&bytes, rep),
        bytes.len() - 4,
        "the decoder does not read the whole of a canonical encoding"
    );
}
