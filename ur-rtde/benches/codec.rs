//! Decode and encode of one data package of ur_rtde's default 58-field recipe, and one
//! lockstep round trip client → simulator → client over loopback TCP.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ur_rtde::control::{ControlConfig, RobotControl, ServoParams};
use ur_rtde::protocol::{
    decode_data_package, decode_reply, ClientSession, Event, OutputRecipe, Reply, SetupType, Value,
    Version, UR_RTDE_DEFAULT_RECIPE,
};
use ur_rtde::sim::{SimConfig, Simulator};

fn sample_values(recipe: &OutputRecipe) -> Vec<Value> {
    recipe
        .types()
        .iter()
        .enumerate()
        .map(|(i, t)| match t.zero() {
            Value::Double(_) => Value::Double(i as f64 * 0.1),
            Value::Vector6d(_) => Value::Vector6d([i as f64; 6]),
            v => v,
        })
        .collect()
}

fn codec(c: &mut Criterion) {
    let recipe = OutputRecipe::for_names(1, UR_RTDE_DEFAULT_RECIPE, 500.0).expect("known fields");
    let values = sample_values(&recipe);
    let mut frame = Vec::new();
    recipe
        .encode_frame_into(Version::V2, &values, &mut frame)
        .expect("fits");
    let mut out = Vec::with_capacity(64);
    let mut g = c.benchmark_group("data_package_58_fields");
    // The path before the zero-copy decoder: the payload is copied out of the frame into the
    // Reply, then every field becomes a Value.
    g.bench_function("decode old: decode_reply + decode_into Vec<Value>", |b| {
        b.iter(|| {
            let (r, _) = decode_reply(black_box(&frame), Version::V2)
                .expect("ok")
                .expect("whole");
            if let Reply::DataPackage { payload, .. } = r {
                recipe.decode_into(&payload, &mut out).expect("ok");
            }
            black_box(out.len())
        })
    });
    g.bench_function(
        "decode zero-copy: decode_data_package + decode_into Vec<Value> (all 58)",
        |b| {
            b.iter(|| {
                let (d, _) = decode_data_package(black_box(&frame), Version::V2)
                    .expect("ok")
                    .expect("whole");
                recipe.decode_into(d.payload, &mut out).expect("ok");
                black_box(out.len())
            })
        },
    );
    g.bench_function(
        "decode zero-copy: decode_data_package + robot_state (10 common fields)",
        |b| {
            b.iter(|| {
                let (d, _) = decode_data_package(black_box(&frame), Version::V2)
                    .expect("ok")
                    .expect("whole");
                black_box(recipe.robot_state(d.payload).expect("ok"))
            })
        },
    );
    let q = recipe.field("actual_q").expect("in the recipe");
    g.bench_function(
        "decode zero-copy: decode_data_package + view + timestamp and actual_q by name",
        |b| {
            b.iter(|| {
                let (d, _) = decode_data_package(black_box(&frame), Version::V2)
                    .expect("ok")
                    .expect("whole");
                let v = recipe.view(d.payload).expect("ok");
                black_box((v.f64("timestamp").expect("ok"), v.value(q.index())))
            })
        },
    );
    // What the client does per package: frame buffer, recipe id and length checks, one copy
    // of the payload into an owned State (one allocation), then the common fields.
    let mut session = started_session(&recipe);
    g.bench_function(
        "client session: handle_bytes + poll_event + robot_state",
        |b| {
            b.iter(|| {
                session.handle_bytes(black_box(&frame)).expect("ok");
                match session.poll_event() {
                    Some(Event::Data(s)) => black_box(s.robot_state()),
                    _ => unreachable!("a data event"),
                }
            })
        },
    );
    let mut buf = Vec::with_capacity(frame.len());
    g.bench_function("encode old: encode_into + Reply::to_bytes", |b| {
        b.iter(|| {
            buf.clear();
            recipe
                .encode_into(black_box(&values), &mut buf)
                .expect("ok");
            let bytes = Reply::DataPackage {
                recipe_id: Some(1),
                payload: std::mem::take(&mut buf),
            }
            .to_bytes(Version::V2)
            .expect("fits");
            black_box(bytes.len())
        })
    });
    let mut buf = Vec::with_capacity(frame.len());
    g.bench_function("encode one pass: encode_frame_into (reused buffer)", |b| {
        b.iter(|| {
            buf.clear();
            recipe
                .encode_frame_into(Version::V2, black_box(&values), &mut buf)
                .expect("ok");
            black_box(buf.len())
        })
    });
    g.finish();
}

/// A session that has negotiated v2, set up `recipe` and started.
fn started_session(recipe: &OutputRecipe) -> ClientSession {
    let mut s = ClientSession::new();
    let feed = |s: &mut ClientSession, r: Reply| {
        s.handle_bytes(&r.to_bytes(Version::V2).expect("fits"))
            .expect("ok")
    };
    s.request_protocol_version(Version::V2).expect("idle");
    feed(&mut s, Reply::ProtocolVersion { accepted: true });
    let names: Vec<&str> = recipe.names().iter().map(String::as_str).collect();
    s.setup_outputs(&names, 500.0).expect("idle");
    feed(
        &mut s,
        Reply::SetupOutputs {
            recipe_id: Some(recipe.id),
            types: recipe.types().iter().map(|t| SetupType::Type(*t)).collect(),
        },
    );
    s.start().expect("idle");
    feed(&mut s, Reply::Start { accepted: true });
    while s.poll_event().is_some() {}
    s
}

fn round_trip(c: &mut Criterion) {
    let sim = Simulator::start(SimConfig {
        lockstep: true,
        ..SimConfig::ephemeral()
    })
    .expect("sim");
    let cfg = ControlConfig {
        script_port: sim.script_addr().port(),
        ..ControlConfig::default()
    };
    let mut robot =
        RobotControl::connect("127.0.0.1", sim.rtde_addr().port(), cfg).expect("control");
    let mut q = robot
        .last_state()
        .and_then(|s| s.actual_q)
        .expect("actual_q");
    let mut k = 0u64;
    c.bench_function(
        "lockstep servo_j round trip (client -> sim -> client, TCP loopback)",
        |b| {
            b.iter(|| {
                k += 1;
                q[0] = 0.1 * (1.0 - ((k as f64) * 0.002).cos());
                black_box(
                    robot
                        .step_servo_j(&q, &ServoParams::default())
                        .expect("step"),
                )
            })
        },
    );
}

criterion_group!(benches, codec, round_trip);
criterion_main!(benches);
