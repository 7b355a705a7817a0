//! Decode and encode of one data package of ur_rtde's default 58-field recipe, and one
//! lockstep round trip client → simulator → client over loopback TCP.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ur_rtde::control::{ControlConfig, RobotControl, ServoParams};
use ur_rtde::protocol::{
    decode_reply, OutputRecipe, Reply, Value, Version, UR_RTDE_DEFAULT_RECIPE,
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
    let payload = recipe.encode(&values).expect("typed");
    let frame = Reply::DataPackage {
        recipe_id: Some(1),
        payload: payload.clone(),
    }
    .to_bytes(Version::V2)
    .expect("fits");
    let mut out = Vec::with_capacity(64);
    let mut g = c.benchmark_group("data_package_58_fields");
    g.bench_function("decode (frame + recipe)", |b| {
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
    let mut buf = Vec::with_capacity(frame.len());
    g.bench_function("encode (recipe + frame)", |b| {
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
    g.finish();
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
                q[0] = 0.1 * ((k as f64) * 0.002).sin();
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
