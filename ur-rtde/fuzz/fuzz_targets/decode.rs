//! Fuzzes the RTDE decoders: requests and replies in v1 and v2, the frame buffer fed in two
//! pieces, the client session, and recipe decoding of data payloads. None may panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ur_rtde::protocol::*;

fuzz_target!(|data: &[u8]| {
    for v in [Version::V1, Version::V2] {
        let _ = decode_request(data, v);
        let _ = decode_reply(data, v);
        let cut = data.first().map_or(0, |b| usize::from(*b) % (data.len() + 1));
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
        let _ = r.decode(data);
    }
});
