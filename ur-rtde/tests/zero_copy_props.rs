//! Property tests of the zero-copy data path (`decode_data_package`, `OutputRecipe::view`,
//! `robot_state`, `encode_frame_into`) against the `Value` path (`decode_reply`,
//! `OutputRecipe::decode`, `Reply::to_bytes`): same bytes, same values, same errors; arbitrary
//! bytes never panic.

use std::sync::Arc;

use proptest::prelude::*;
use ur_rtde::protocol::*;
use ur_rtde::{Error, ProtocolError};

fn version() -> impl Strategy<Value = Version> {
    prop_oneof![Just(Version::V1), Just(Version::V2)]
}

fn finite() -> impl Strategy<Value = f64> {
    prop::num::f64::NORMAL | prop::num::f64::ZERO | prop::num::f64::SUBNORMAL
}

fn value_of(t: FieldType) -> BoxedStrategy<Value> {
    match t {
        FieldType::Bool => any::<bool>().prop_map(Value::Bool).boxed(),
        FieldType::Uint8 => any::<u8>().prop_map(Value::Uint8).boxed(),
        FieldType::Uint32 => any::<u32>().prop_map(Value::Uint32).boxed(),
        FieldType::Uint64 => any::<u64>().prop_map(Value::Uint64).boxed(),
        FieldType::Int32 => any::<i32>().prop_map(Value::Int32).boxed(),
        FieldType::Double => finite().prop_map(Value::Double).boxed(),
        FieldType::Vector3d => prop::array::uniform3(finite())
            .prop_map(Value::Vector3d)
            .boxed(),
        FieldType::Vector6d => prop::array::uniform6(finite())
            .prop_map(Value::Vector6d)
            .boxed(),
        FieldType::Vector6Int32 => prop::array::uniform6(any::<i32>())
            .prop_map(Value::Vector6Int32)
            .boxed(),
        FieldType::Vector6Uint32 => prop::array::uniform6(any::<u32>())
            .prop_map(Value::Vector6Uint32)
            .boxed(),
    }
}

/// A recipe of distinct fields of the real output table (so the common fields appear in
/// random places and combinations) with a value of the right type for each.
fn recipe_and_values() -> impl Strategy<Value = (OutputRecipe, Vec<Value>)> {
    (
        prop::sample::subsequence(OUTPUT_FIELDS.to_vec(), 0..60).prop_shuffle(),
        any::<u8>(),
    )
        .prop_flat_map(|(fields, id)| {
            let names: Vec<&'static str> = fields.iter().map(|(n, _)| *n).collect();
            let recipe = OutputRecipe::for_names(id, &names, 500.0).expect("table fields");
            let values: Vec<BoxedStrategy<Value>> =
                fields.iter().map(|(_, t)| value_of(*t)).collect();
            (Just(recipe), values)
        })
}

/// The common fields as the `Value` path sees them (by name, with the expected type).
fn expected_robot_state(recipe: &OutputRecipe, values: &[Value]) -> RobotState {
    let get = |n: &str| recipe.index_of(n).map(|i| values[i]);
    let f = |n: &str| match get(n) {
        Some(Value::Double(x)) => Some(x),
        _ => None,
    };
    let v6 = |n: &str| match get(n) {
        Some(Value::Vector6d(x)) => Some(x),
        _ => None,
    };
    let i = |n: &str| match get(n) {
        Some(Value::Int32(x)) => Some(x),
        _ => None,
    };
    let u = |n: &str| match get(n) {
        Some(Value::Uint32(x)) => Some(x),
        _ => None,
    };
    RobotState {
        timestamp: f("timestamp"),
        actual_q: v6("actual_q"),
        actual_qd: v6("actual_qd"),
        target_q: v6("target_q"),
        actual_tcp_pose: v6("actual_TCP_pose"),
        robot_mode: i("robot_mode"),
        safety_mode: i("safety_mode"),
        runtime_state: u("runtime_state"),
        robot_status_bits: u("robot_status_bits"),
        safety_status_bits: u("safety_status_bits"),
    }
}

/// Values compared by their encoding (so NaN payloads compare equal to themselves).
fn bytes_of(values: &[Value]) -> Vec<u8> {
    let mut out = Vec::new();
    values.iter().for_each(|v| v.encode(&mut out));
    out
}

proptest! {
    #[test]
    fn zero_copy_agrees_with_the_value_path((recipe, values) in recipe_and_values(), v in version()) {
        // Encode: one pass into a buffer with something already in it = payload + Reply framing.
        let mut frame = vec![0xAB];
        recipe.encode_frame_into(v, &values, &mut frame).unwrap();
        prop_assert_eq!(frame.remove(0), 0xAB);
        let old = Reply::DataPackage {
            recipe_id: (v == Version::V2).then_some(recipe.id),
            payload: recipe.encode(&values).unwrap(),
        }
        .to_bytes(v)
        .unwrap();
        prop_assert_eq!(&frame, &old);

        // Decode: the borrowed frame is what decode_reply copies out.
        let (d, used) = decode_data_package(&frame, v).unwrap().unwrap();
        prop_assert_eq!(used, frame.len());
        let (r, _) = decode_reply(&frame, v).unwrap().unwrap();
        prop_assert_eq!(
            r,
            Reply::DataPackage { recipe_id: d.recipe_id, payload: d.payload.to_vec() }
        );
        let decoded = recipe.decode(d.payload).unwrap();
        prop_assert_eq!(&decoded, &values);

        let view = recipe.view(d.payload).unwrap();
        prop_assert_eq!(view.values(), values.clone());
        for (i, (name, val)) in recipe.names().iter().zip(&values).enumerate() {
            prop_assert_eq!(view.value(i), Some(*val));
            prop_assert_eq!(view.get(name), Some(*val));
            let f = recipe.field(name).unwrap();
            prop_assert_eq!((f.index(), f.field_type()), (i, val.field_type()));
            match *val {
                Value::Double(x) => prop_assert_eq!(view.f64(name).unwrap(), x),
                Value::Vector6d(x) => prop_assert_eq!(view.vector6(name).unwrap(), x),
                Value::Int32(x) => prop_assert_eq!(view.i32(name).unwrap(), x),
                Value::Uint32(x) => prop_assert_eq!(view.u32(name).unwrap(), x),
                _ => {
                    let wrong = matches!(view.f64(name), Err(Error::FieldType { .. }));
                    prop_assert!(wrong);
                }
            }
        }
        prop_assert_eq!(view.value(values.len()), None);
        let expected = expected_robot_state(&recipe, &values);
        prop_assert_eq!(recipe.robot_state(d.payload).unwrap(), expected);
        prop_assert_eq!(view.robot_state(), expected);

        // The owned state and the session's data event read the same.
        let recipe = Arc::new(recipe);
        let state = State::new(recipe.clone(), &values).unwrap();
        prop_assert_eq!(state.payload(), d.payload);
        prop_assert_eq!(state.robot_state(), expected);
        prop_assert_eq!(state.values(), values);
    }

    /// Truncated or extended payloads give the same typed length error on both paths.
    #[test]
    fn wrong_lengths_are_typed_errors((recipe, values) in recipe_and_values(), cut in any::<prop::sample::Index>(), extra in 1usize..9) {
        let payload = recipe.encode(&values).unwrap();
        let short = &payload[..cut.index(payload.len() + 1)];
        let mut long = payload.clone();
        long.extend(std::iter::repeat_n(0u8, extra));
        for p in [short, &long[..]] {
            if p.len() == payload.len() {
                continue;
            }
            let want = ProtocolError::DataLength {
                recipe_id: recipe.id,
                expected: payload.len(),
                actual: p.len(),
            };
            prop_assert_eq!(recipe.view(p).err(), Some(want.clone()));
            prop_assert_eq!(recipe.robot_state(p).err(), Some(want.clone()));
            prop_assert_eq!(recipe.decode(p).err(), Some(want.clone()));
            let state = State::from_payload(Arc::new(recipe.clone()), p.to_vec()).err();
            prop_assert_eq!(state, Some(want));
        }
    }

    /// Arbitrary bytes never panic in the zero-copy decoder, agree with `decode_reply` on
    /// every frame, and a payload of the right length reads the same through both paths.
    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..1400), v in version()) {
        let recipe = OutputRecipe::for_names(1, UR_RTDE_DEFAULT_RECIPE, 500.0).unwrap();
        let zero_copy = decode_data_package(&bytes, v);
        match (&zero_copy, decode_reply(&bytes, v)) {
            (Ok(None), old) => prop_assert_eq!(old, Ok(None)),
            (Ok(Some((d, used))), Ok(Some((Reply::DataPackage { recipe_id, payload }, n)))) => {
                prop_assert_eq!((d.recipe_id, d.payload, *used), (recipe_id, &payload[..], n));
            }
            (Ok(Some(_)), old) => prop_assert!(false, "zero-copy decoded a frame, old: {old:?}"),
            (Err(e), Ok(Some((r, _)))) => {
                let not_data = !matches!(r, Reply::DataPackage { .. });
                prop_assert!(not_data, "{e}");
            }
            (Err(_), _) => {}
        }
        for p in [&bytes[..], bytes.get(4..).unwrap_or_default()] {
            let _ = recipe.robot_state(p);
            if let Ok(view) = recipe.view(p) {
                let _ = (view.f64("timestamp"), view.vector6("actual_q"), view.u32("robot_mode"));
                prop_assert_eq!(bytes_of(&view.values()), bytes_of(&recipe.decode(p).unwrap()));
            }
        }
        let n = recipe.payload_len();
        if bytes.len() >= n {
            let p = &bytes[..n];
            let view = recipe.view(p).unwrap();
            let old = recipe.decode(p).unwrap();
            prop_assert_eq!(bytes_of(&view.values()), bytes_of(&old));
            let rs = view.robot_state();
            let ts = rs.timestamp.map(f64::to_bits);
            prop_assert_eq!(ts, old[0].as_f64().map(f64::to_bits));
        }
    }
}

#[test]
fn encode_frame_errors_leave_the_buffer_as_it_was() {
    let recipe = OutputRecipe::for_names(4, &["timestamp", "robot_mode"], 500.0).unwrap();
    let mut out = vec![1, 2, 3];
    let wrong = recipe.encode_frame_into(
        Version::V2,
        &[Value::Double(0.5), Value::Uint32(7)],
        &mut out,
    );
    assert_eq!(
        wrong,
        Err(ProtocolError::TypeMismatch {
            name: "robot_mode".into(),
            expected: FieldType::Int32,
            actual: FieldType::Uint32
        })
    );
    assert_eq!(out, [1, 2, 3]);
    let few = recipe.encode_frame_into(Version::V1, &[Value::Double(0.5)], &mut out);
    assert!(matches!(
        few,
        Err(ProtocolError::ValueCount {
            expected: 2,
            actual: 1,
            ..
        })
    ));
    assert_eq!(out, [1, 2, 3]);
    // A package over the 16-bit size field: 1366 × 48 bytes.
    let names: Vec<String> = (0..1366).map(|i| format!("f{i}")).collect();
    let types = vec![SetupType::Type(FieldType::Vector6d); names.len()];
    let big = OutputRecipe::from_reply(1, &names, &types, 500.0).unwrap();
    let values = vec![Value::Vector6d([0.0; 6]); names.len()];
    let err = big.encode_frame_into(Version::V2, &values, &mut out);
    assert_eq!(
        err,
        Err(ProtocolError::PackageTooLarge {
            len: 3 + 1 + 1366 * 48
        })
    );
    assert_eq!(out, [1, 2, 3]);
    let input = InputRecipe::for_names(2, &["input_int_register_24"]).unwrap();
    input
        .encode_frame_into(&[Value::Int32(-2)], &mut out)
        .unwrap();
    assert_eq!(out, [1, 2, 3, 0, 8, b'U', 2, 0xFF, 0xFF, 0xFF, 0xFE]);
}

#[test]
fn a_frame_of_another_type_is_not_a_data_package() {
    let bytes = Reply::Start { accepted: true }
        .to_bytes(Version::V2)
        .unwrap();
    assert_eq!(
        decode_data_package(&bytes, Version::V2),
        Err(ProtocolError::UnexpectedReply {
            ptype: b'S',
            expected: "a data package"
        })
    );
    assert_eq!(
        decode_data_package(&[0, 3, b'U'], Version::V2),
        Err(ProtocolError::PayloadLength {
            ptype: b'U',
            expected: 1,
            actual: 0
        })
    );
    let (d, used) = decode_data_package(&[0, 3, b'U', 9], Version::V1)
        .unwrap()
        .unwrap();
    assert_eq!((d.recipe_id, d.payload, used), (None, &[][..], 3));
    assert_eq!(
        decode_data_package(&[0, 2, b'U'], Version::V1),
        Err(ProtocolError::FrameTooShort { size: 2 })
    );
}

#[test]
fn state_new_checks_the_values_against_the_recipe() {
    let recipe = Arc::new(OutputRecipe::for_names(1, &["timestamp"], 500.0).unwrap());
    assert!(matches!(
        State::new(recipe.clone(), &[Value::Int32(1)]),
        Err(ProtocolError::TypeMismatch { .. })
    ));
    assert!(matches!(
        State::new(recipe.clone(), &[]),
        Err(ProtocolError::ValueCount { .. })
    ));
    let s = State::new(recipe, &[Value::Double(2.5)]).unwrap();
    assert!(matches!(
        s.vector6("timestamp"),
        Err(Error::FieldType {
            expected: "VECTOR6D",
            ..
        })
    ));
    assert!(matches!(s.i32("actual_q"), Err(Error::MissingField { .. })));
    assert_eq!(s.get("timestamp"), Some(Value::Double(2.5)));
}
