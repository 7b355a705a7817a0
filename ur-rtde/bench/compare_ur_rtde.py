"""Side-by-side client cost: SDU's ur_rtde 1.6.5 (PyPI `ur-rtde`) and this crate's client,
against one `ur-rtde-sim` in the same run, alternating rounds.

    python ur-rtde/bench/compare_ur_rtde.py [--seconds 5] [--rounds 2] [--host 127.0.0.77]

Run from the repository root with a python that has `ur-rtde==1.6.5` installed. It builds
`ur-rtde-sim` and the `client_cost` example in release mode (honouring CARGO_TARGET_DIR) and
starts the simulator on HOST (a loopback address of its own: ur_rtde's control interface needs
the fixed ports 30004/29999/30003, so several simulators can only coexist on different
addresses).

What is measured, on both sides:

* receive: ur_rtde's `RTDEReceiveInterface(host)` with its default recipe (58 fields at
  500 Hz) against our `RtdeClient` with `UR_RTDE_DEFAULT_RECIPE` at 500 Hz. CPU time of the
  client process's threads over the window (`/proc/<pid>/task/*/schedstat`, nanoseconds on the
  CPU), divided by the packages received. ur_rtde parses every package into its state in a
  background thread while the Python thread sleeps; our client is driven by one thread that
  calls `receive()` (and then reads the 10 common fields, or decodes all 58 values). Packages
  for ur_rtde are counted from the controller timestamps (span / 0.002 s), which the
  simulator advances by one cycle per package sent unless it skipped cycles under load; ours
  are counted exactly (both counts are printed for our client).
* servoJ: wall time of one servo command call in the calling thread (p50, p99), one command
  per 500 Hz state: ur_rtde's `RTDEControlInterface.servoJ(q, 0.5, 0.5, 0.002, 0.1, 300)`
  from Python (so it includes the pybind11 call and list conversion, ~1 us) against our
  `RobotControl::servo_j` from Rust. Both encode an input data package and write it to the
  socket; neither waits for the controller.
"""
import argparse
import glob
import json
import os
import socket
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def target_dir():
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)["target_directory"]


def proc_cpu_ns(pid="self"):
    total = 0
    for f in glob.glob(f"/proc/{pid}/task/*/schedstat"):
        try:
            with open(f) as fh:
                total += int(fh.read().split()[0])
        except (OSError, ValueError, IndexError):
            pass  # a thread that ended between the listing and the read
    return total


def wait_ports(host, ports, proc):
    for port in ports:
        for _ in range(200):
            try:
                socket.create_connection((host, port), 0.2).close()
                break
            except OSError:
                if proc.poll() is not None:
                    sys.exit(f"simulator exited before listening on {port}")
                time.sleep(0.05)


def start_sim(binary, host, extra=()):
    p = subprocess.Popen([binary, "--host", host, *extra], stdout=subprocess.DEVNULL)
    wait_ports(host, [30004, 29999, 30003], p)
    return p


def stop(p):
    p.terminate()
    try:
        p.wait(5)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


def ur_rtde_receive(host, seconds):
    import rtde_receive

    rr = rtde_receive.RTDEReceiveInterface(host)
    time.sleep(0.5)  # settle
    cpu0, ts0 = proc_cpu_ns(), rr.getTimestamp()
    t0 = time.perf_counter()
    time.sleep(seconds)
    cpu1, ts1 = proc_cpu_ns(), rr.getTimestamp()
    wall = time.perf_counter() - t0
    n = len(rr.getActualQ())
    rr.disconnect()
    packages = round((ts1 - ts0) / 0.002)
    return {"client": "ur_rtde", "what": "receive (background thread)", "wall_s": wall,
            "cpu_ns": cpu1 - cpu0, "packages": packages, "timestamp_span_s": ts1 - ts0, "q": n}


def ours_receive(example, host, seconds):
    out = subprocess.run([example, host, str(seconds)], check=True, capture_output=True, text=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def ur_rtde_servo(host, seconds):
    import rtde_control
    import rtde_receive

    rr = rtde_receive.RTDEReceiveInterface(host)
    rc = rtde_control.RTDEControlInterface(host)
    q = list(rr.getActualQ())
    q0 = q[0]
    lat = []
    end = time.time() + seconds
    k = 0
    while time.time() < end:
        ts = rr.getTimestamp()
        k += 1
        q[0] = q0 + 0.01 * ((k % 200) / 200.0)
        t = time.perf_counter_ns()
        rc.servoJ(q, 0.5, 0.5, 0.002, 0.1, 300)
        lat.append(time.perf_counter_ns() - t)
        while rr.getTimestamp() == ts and time.time() < end:
            time.sleep(0.0002)
    rc.servoStop()
    rc.stopScript()
    rc.disconnect()
    rr.disconnect()
    lat.sort()
    return {"client": "ur_rtde", "what": "servoJ call", "n": len(lat),
            "p50_ns": lat[len(lat) // 2], "p99_ns": lat[int((len(lat) - 1) * 0.99)]}


def ours_servo(example, host, seconds):
    out = subprocess.run([example, host, str(seconds), "servo"], check=True,
                         capture_output=True, text=True)
    return [json.loads(line) for line in out.stdout.splitlines() if line.startswith("{")]


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if len(xs) % 2 else 0.5 * (xs[len(xs) // 2 - 1] + xs[len(xs) // 2])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--host", default="127.0.0.77")
    a = ap.parse_args()
    subprocess.run(["cargo", "build", "--quiet", "--release", "-p", "ur-rtde",
                    "--bin", "ur-rtde-sim", "--example", "client_cost"], cwd=ROOT, check=True)
    rel = os.path.join(target_dir(), "release")
    sim_bin, example = os.path.join(rel, "ur-rtde-sim"), os.path.join(rel, "examples", "client_cost")

    rows = []
    sim = start_sim(sim_bin, a.host)
    try:
        for r in range(a.rounds):
            rows.append(ur_rtde_receive(a.host, a.seconds))
            rows.extend(ours_receive(example, a.host, a.seconds))
            rows.append(ur_rtde_servo(a.host, a.seconds))
            rows.extend(ours_servo(example, a.host, a.seconds))
    finally:
        stop(sim)
    for row in rows:
        print(json.dumps(row))

    def per_package(rs):
        return median([x["cpu_ns"] / max(x["packages"], 1) for x in rs])

    print()
    print("| measurement | ur_rtde 1.6.5 | ours | ur_rtde / ours |")
    print("|---|---|---|---|")
    ref = per_package([x for x in rows if x["client"] == "ur_rtde" and x["what"].startswith("receive")])
    for what in ["receive+none", "receive+robot_state", "receive+all_values"]:
        mine = per_package([x for x in rows if x["client"] == "ours" and x["what"] == what])
        print(f"| CPU per 58-field package at 500 Hz, ours: {what} | {ref / 1e3:.2f} us | "
              f"{mine / 1e3:.2f} us | {ref / mine:.2f} |")
    for key in ["p50_ns", "p99_ns"]:
        ref = median([x[key] for x in rows if x["client"] == "ur_rtde" and x["what"] == "servoJ call"])
        mine = median([x[key] for x in rows if x["client"] == "ours" and x["what"] == "servo_j call"])
        print(f"| servo command call, {key[:3]} wall time | {ref / 1e3:.2f} us | {mine / 1e3:.2f} us | "
              f"{ref / mine:.2f} |")


if __name__ == "__main__":
    main()
