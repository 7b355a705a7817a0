//! Property tests of the sans-IO codec: round trips for every package and type, split frames,
//! arbitrary bytes.

use proptest::prelude::*;
use ur_rtde::protocol::*;

fn version() -> impl Strategy<Value = Version> {
    prop_oneof![Just(Version::V1), Just(Version::V2)]
}

fn name() -> impl Strategy<Value = String> {
    "[a-zA-Z_][a-zA-Z0-9_]{0,30}"
}

fn names() -> impl Strategy<Value = Vec<String>> {
    prop::collection::vec(name(), 0..40)
}

fn text() -> impl Strategy<Value = TextMessage> {
    ("[ -~]{0,200}", "[ -~]{0,40}", 0u8..=255).prop_map(|(m, s, l)| TextMessage {
        level: MessageLevel::from_byte(l),
        message: m,
        source: s,
    })
}

fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL
}

fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<bool>().prop_map(Value::Bool),
        any::<u8>().prop_map(Value::Uint8),
        any::<u32>().prop_map(Value::Uint32),
        any::<u64>().prop_map(Value::Uint64),
        any::<i32>().prop_map(Value::Int32),
        finite().prop_map(Value::Double),
        prop::array::uniform3(finite()).prop_map(Value::Vector3d),
        prop::array::uniform6(finite()).prop_map(Value::Vector6d),
        prop::array::uniform6(any::<i32>()).prop_map(Value::Vector6Int32),
        prop::array::uniform6(any::<u32>()).prop_map(Value::Vector6Uint32),
    ]
}

fn setup_type() -> impl Strategy<Value = SetupType> {
    prop_oneof![
        Just(SetupType::NotFound),
        Just(SetupType::InUse),
        prop::sample::select(FieldType::ALL.to_vec()).prop_map(SetupType::Type),
    ]
}

fn request(v: Version) -> impl Strategy<Value = Request> {
    prop_oneof![
        any::<u16>().prop_map(Request::RequestProtocolVersion),
        Just(Request::GetUrcontrolVersion),
        text().prop_map(Request::TextMessage),
        (any::<u8>(), prop::collection::vec(any::<u8>(), 0..600))
            .prop_map(|(recipe_id, payload)| Request::DataPackage { recipe_id, payload }),
        (finite(), names()).prop_map(move |(f, names)| Request::SetupOutputs {
            frequency_hz: (v == Version::V2).then_some(f),
            names
        }),
        names().prop_map(|names| Request::SetupInputs { names }),
        Just(Request::Start),
        Just(Request::Pause),
    ]
}

fn reply(v: Version) -> impl Strategy<Value = Reply> {
    let id = move |id: u8| (v == Version::V2).then_some(id);
    prop_oneof![
        any::<bool>().prop_map(|accepted| Reply::ProtocolVersion { accepted }),
        any::<[u32; 4]>().prop_map(|a| Reply::UrcontrolVersion(ControllerVersion {
            major: a[0],
            minor: a[1],
            bugfix: a[2],
            build: a[3]
        })),
        text().prop_map(move |mut m| {
            if v == Version::V1 {
                m.source.clear();
            }
            Reply::TextMessage(m)
        }),
        (any::<u8>(), prop::collection::vec(any::<u8>(), 0..600)).prop_map(move |(i, payload)| {
            Reply::DataPackage {
                recipe_id: id(i),
                payload,
            }
        }),
        (any::<u8>(), prop::collection::vec(setup_type(), 0..60)).prop_map(move |(i, types)| {
            Reply::SetupOutputs {
                recipe_id: id(i),
                types,
            }
        }),
        (any::<u8>(), prop::collection::vec(setup_type(), 0..60))
            .prop_map(|(recipe_id, types)| Reply::SetupInputs { recipe_id, types }),
        any::<bool>().prop_map(|accepted| Reply::Start { accepted }),
        any::<bool>().prop_map(|accepted| Reply::Pause { accepted }),
    ]
}

fn request_with_version() -> impl Strategy<Value = (Version, Request)> {
    version().prop_flat_map(|v| request(v).prop_map(move |r| (v, r)))
}

fn reply_with_version() -> impl Strategy<Value = (Version, Reply)> {
    version().prop_flat_map(|v| reply(v).prop_map(move |r| (v, r)))
}

proptest! {
    #[test]
    fn request_round_trip((v, req) in request_with_version()) {
        let bytes = req.to_bytes(v).unwrap();
        prop_assert_eq!(usize::from(u16::from_be_bytes([bytes[0], bytes[1]])), bytes.len());
        let (back, used) = decode_request(&bytes, v).unwrap().unwrap();
        prop_assert_eq!(used, bytes.len());
        prop_assert_eq!(back, req);
    }

    #[test]
    fn reply_round_trip((v, rep) in reply_with_version()) {
        let bytes = rep.to_bytes(v).unwrap();
        let (back, used) = decode_reply(&bytes, v).unwrap().unwrap();
        prop_assert_eq!(used, bytes.len());
        prop_assert_eq!(back, rep);
    }

    #[test]
    fn values_round_trip(values in prop::collection::vec(value(), 0..70)) {
        let names: Vec<String> = (0..values.len()).map(|i| format!("f{i}")).collect();
        let types: Vec<SetupType> = values.iter().map(|v| SetupType::Type(v.field_type())).collect();
        let recipe = OutputRecipe::from_reply(3, &names, &types, 500.0).unwrap();
        let payload = recipe.encode(&values).unwrap();
        prop_assert_eq!(payload.len(), recipe.payload_len());
        prop_assert_eq!(recipe.decode(&payload).unwrap(), values.clone());
        // One byte short or long is a typed error, never a panic.
        prop_assert!(recipe.decode(&payload[..payload.len().saturating_sub(1)]).is_err() || payload.is_empty());
        let mut long = payload.clone();
        long.push(0);
        let is_length_error = matches!(recipe.decode(&long), Err(ur_rtde::ProtocolError::DataLength { .. }));
        prop_assert!(is_length_error);
    }

    /// A stream of packages split at every byte decodes to the same packages.
    #[test]
    fn split_frames_decode_the_same((v, reps) in version().prop_flat_map(|v| prop::collection::vec(reply(v), 1..6).prop_map(move |r| (v, r))), cut in any::<prop::sample::Index>()) {
        let mut stream = Vec::new();
        for r in &reps {
            r.encode(v, &mut stream).unwrap();
        }
        let cut = cut.index(stream.len() + 1);
        let mut fb = FrameBuffer::default();
        let mut out = Vec::new();
        fb.push(&stream[..cut]);
        while let Some(r) = fb.next_reply(v).unwrap() { out.push(r); }
        fb.push(&stream[cut..]);
        while let Some(r) = fb.next_reply(v).unwrap() { out.push(r); }
        prop_assert_eq!(out, reps.clone());
        // Byte by byte.
        let mut fb = FrameBuffer::default();
        let mut out = Vec::new();
        for b in &stream {
            fb.push(std::slice::from_ref(b));
            while let Some(r) = fb.next_reply(v).unwrap() { out.push(r); }
        }
        prop_assert_eq!(out, reps);
        prop_assert_eq!(fb.pending(), 0);
    }

    /// Arbitrary bytes never panic in any decoder, and a framing error empties the buffer.
    #[test]
    fn garbage_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..400), v in version()) {
        let _ = decode_request(&bytes, v);
        let _ = decode_reply(&bytes, v);
        let mut fb = FrameBuffer::default();
        fb.push(&bytes);
        for _ in 0..bytes.len() + 1 {
            if let Ok(None) = fb.next_request(v) {
                break;
            }
        }
        prop_assert!(fb.pending() <= bytes.len());
        let mut s = ClientSession::new();
        let mut ok = s.handle_bytes(&bytes).is_ok();
        for _ in 0..bytes.len() + 1 {
            if ok { break; }
            ok = s.handle_bytes(&[]).is_ok();
        }
        // Every malformed frame is consumed, so the session drains to Ok.
        prop_assert!(ok);
    }
}

#[test]
fn every_field_in_the_table_has_a_type_and_registers_cover_their_ranges() {
    for (n, t) in OUTPUT_FIELDS {
        assert_eq!(output_field_type(n), Some(*t), "{n}");
    }
    for (n, t) in INPUT_FIELDS {
        assert_eq!(input_field_type(n), Some(*t), "{n}");
    }
    for i in 0..48 {
        assert_eq!(
            input_field_type(&format!("input_int_register_{i}")),
            Some(FieldType::Int32)
        );
        assert_eq!(
            output_field_type(&format!("output_double_register_{i}")),
            Some(FieldType::Double)
        );
        assert_eq!(
            output_field_type(&format!("input_double_register_{i}")),
            Some(FieldType::Double)
        );
    }
    for i in 64..128 {
        assert_eq!(
            input_field_type(&format!("input_bit_register_{i}")),
            Some(FieldType::Bool)
        );
        assert_eq!(
            output_field_type(&format!("output_bit_register_{i}")),
            Some(FieldType::Bool)
        );
    }
    assert_eq!(input_field_type("output_int_register_3"), None);
    assert_eq!(input_field_type("input_bit_register_63"), None);
    assert_eq!(output_field_type("input_int_register_007"), None);
    let r = OutputRecipe::for_names(1, UR_RTDE_DEFAULT_RECIPE, 500.0).unwrap();
    assert_eq!(r.names().len(), 58);
    // 1 176 payload bytes: a 1 180-byte v2 frame with the header and the recipe id.
    assert_eq!(r.payload_len(), 1176);
}

#[test]
fn trailing_comma_and_empty_names_are_dropped() {
    let mut bytes = vec![0, 0, b'I'];
    bytes.extend_from_slice(b"a,b,,c,");
    let n = bytes.len() as u16;
    bytes[..2].copy_from_slice(&n.to_be_bytes());
    let (req, _) = decode_request(&bytes, Version::V2).unwrap().unwrap();
    assert_eq!(
        req,
        Request::SetupInputs {
            names: vec!["a".into(), "b".into(), "c".into()]
        }
    );
}

#[test]
fn malformed_frames_give_typed_errors() {
    use ur_rtde::ProtocolError as E;
    assert!(matches!(
        decode_reply(&[0, 2, b'S'], Version::V2),
        Err(E::FrameTooShort { size: 2 })
    ));
    assert!(matches!(
        decode_reply(&[0, 3, b'Z'], Version::V2),
        Err(E::UnknownPackageType { ptype: b'Z' })
    ));
    assert!(matches!(
        decode_reply(&[0, 5, b'S', 1, 1], Version::V2),
        Err(E::PayloadLength {
            ptype: b'S',
            expected: 1,
            actual: 2
        })
    ));
    assert!(matches!(
        decode_request(&[0, 4, b'V', 2], Version::V2),
        Err(E::PayloadLength { .. })
    ));
    let mut long = vec![0, 0, b'I'];
    long.extend(std::iter::repeat_n(b'a', 3000));
    let n = long.len() as u16;
    long[..2].copy_from_slice(&n.to_be_bytes());
    assert!(matches!(
        decode_request(&long, Version::V2),
        Err(E::NamesTooLong { len: 3000, .. })
    ));
    let too_many: Vec<String> = (0..200)
        .map(|i| format!("input_double_register_{i}"))
        .collect();
    assert!(matches!(
        Request::SetupInputs { names: too_many }.to_bytes(Version::V2),
        Err(E::NamesTooLong { .. })
    ));
    assert!(matches!(
        decode_reply(&[0, 7, b'O', 1, b'F', b'O', b'O'], Version::V2),
        Err(E::UnknownTypeName { index: 0, .. })
    ));
}

#[test]
fn session_surfaces_text_messages_during_setup_and_names_rejected_fields() {
    let mut s = ClientSession::new();
    s.request_protocol_version(Version::V2).unwrap();
    let mut bytes = Reply::TextMessage(TextMessage {
        level: MessageLevel::Warning,
        message: "hello".into(),
        source: "test".into(),
    })
    .to_bytes(Version::V1)
    .unwrap();
    // v1 controller text: level + message.
    assert_eq!(&bytes[3..], &[2, b'h', b'e', b'l', b'l', b'o']);
    Reply::ProtocolVersion { accepted: true }
        .encode(Version::V1, &mut bytes)
        .unwrap();
    s.handle_bytes(&bytes).unwrap();
    assert!(matches!(s.poll_event(), Some(Event::Text(m)) if m.message == "hello"));
    assert!(matches!(
        s.poll_event(),
        Some(Event::ProtocolVersion { accepted: true, .. })
    ));
    s.setup_inputs(&["input_int_register_24", "nope"]).unwrap();
    s.handle_bytes(
        &Reply::SetupInputs {
            recipe_id: 0,
            types: vec![SetupType::InUse, SetupType::NotFound],
        }
        .to_bytes(Version::V2)
        .unwrap(),
    )
    .unwrap();
    assert_eq!(
        s.poll_event(),
        Some(Event::SetupRejected {
            request: "inputs",
            not_found: vec!["nope".into()],
            in_use: vec!["input_int_register_24".into()]
        })
    );
    // A reply with nothing pending is an error, and the session carries on.
    assert!(s
        .handle_bytes(
            &Reply::Start { accepted: true }
                .to_bytes(Version::V2)
                .unwrap()
        )
        .is_err());
    assert!(s.handle_bytes(&[]).is_ok());
    // Setup while started is refused locally.
    s.start().unwrap();
    s.handle_bytes(
        &Reply::Start { accepted: true }
            .to_bytes(Version::V2)
            .unwrap(),
    )
    .unwrap();
    assert!(s.setup_outputs(&["timestamp"], 500.0).is_err());
}

/// A v2 setup reply with recipe id 0 is a refusal even when every field exists (a frequency
/// the controller does not accept); an input reply with id 0 too.
#[test]
fn recipe_id_zero_is_a_refusal() {
    let mut s = ClientSession::new();
    s.request_protocol_version(Version::V2).unwrap();
    s.handle_bytes(
        &Reply::ProtocolVersion { accepted: true }
            .to_bytes(Version::V2)
            .unwrap(),
    )
    .unwrap();
    s.setup_outputs(&["timestamp"], 500.0).unwrap();
    let reply = Reply::SetupOutputs {
        recipe_id: Some(0),
        types: vec![SetupType::Type(FieldType::Double)],
    };
    s.handle_bytes(&reply.to_bytes(Version::V2).unwrap())
        .unwrap();
    s.setup_inputs(&["input_int_register_30"]).unwrap();
    let reply = Reply::SetupInputs {
        recipe_id: 0,
        types: vec![SetupType::Type(FieldType::Int32)],
    };
    s.handle_bytes(&reply.to_bytes(Version::V2).unwrap())
        .unwrap();
    let events: Vec<Event> = std::iter::from_fn(|| s.poll_event()).collect();
    let refusals: Vec<&str> = events
        .iter()
        .filter_map(|e| match e {
            Event::SetupRejected {
                request,
                not_found,
                in_use,
            } if not_found.is_empty() && in_use.is_empty() => Some(*request),
            _ => None,
        })
        .collect();
    assert_eq!(refusals, ["outputs", "inputs"], "{events:?}");
}
