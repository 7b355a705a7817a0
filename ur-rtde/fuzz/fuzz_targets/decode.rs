//! Fuzzes the RTDE decoders: requests and replies in v1 and v2, the frame buffer fed in two
//! pieces, the client session, recipe decoding of data payloads, and the zero-copy path
//! (`decode_data_package`, `OutputRecipe::view`, `robot_state`). None may panic, and the
//! zero-copy decoder must agree with `decode_reply` and `OutputRecipe::decode`.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ur_rtde::protocol::*;

fuzz_target!(|data: &[u8]| {
    for v in [Version::V1, Version::V2] {
        let _ = decode_request(data, v);
        let old = decode_reply(data, v);
        match (decode_data_package(data, v), old) {
            (Ok(None), old) => assert_eq!(old, Ok(None)),
            (Ok(Some((d, used))), Ok(Some((Reply::DataPackage { recipe_id, payload }, n)))) => {
                assert_eq!((d.recipe_id, d.payload, used), (recipe_id, &payload[..], n));
            }
            (Ok(Some(_)), old) => panic!("zero-copy decoded a data package, decode_reply: {old:?}"),
            (Err(_), Ok(Some((r, _)))) => assert!(!matches!(r, Reply::DataPackage { .. })),
            (Err(_), _) => {}
        }
        let cut = data
            .first()
            .map_or(0, |b| usize::from(*b) % (data.len() + 1));
        let mut fb = FrameBuffer::default();
        fb.push(&data[..cut]);
        while let Ok(Some(_)) = fb.next_request(v) {}
        fb.push(&data[cut..]);
        for _ in 0..data.len() + 1 {
            match fb.next_reply(v) {
                Ok(None) => break,
                _ => {}
            }
        }
    }
    let mut s = ClientSession::new();
    let _ = s.handle_bytes(data);
    for _ in 0..data.len() + 1 {
        if s.handle_bytes(&[]).is_ok() {
            break;
        }
    }
    if let Ok(r) = OutputRecipe::for_names(1, UR_RTDE_DEFAULT_RECIPE, 500.0) {
        let old = r.decode(data);
        let _ = r.robot_state(data);
        match r.view(data) {
            Ok(view) => {
                let _ = (
                    view.f64("timestamp"),
                    view.vector6("actual_q"),
                    view.i32("robot_mode"),
                );
                let _ = view.robot_state();
                let mut a = Vec::new();
                view.values().iter().for_each(|x| x.encode(&mut a));
                let mut b = Vec::new();
                old.expect("same length accepted")
                    .iter()
                    .for_each(|x| x.encode(&mut b));
                assert_eq!(a, b);
            }
            Err(e) => assert_eq!(Err(e), old.map(|_| ())),
        }
        // A payload of the right length cut from the input, if it is long enough.
        if let Some(p) = data.get(..r.payload_len()) {
            let view = r.view(p).expect("right length");
            assert_eq!(view.values().len(), r.names().len());
        }
    }
});
