"""Interoperability test: SDU's ur_rtde 1.6.5 (PyPI `ur-rtde`) against our simulator.

The simulator must already listen on HOST (default 127.0.0.1) ports 30004, 29999, 30003
(ur_rtde's control interface cannot be given other ports), booted as a UR5e boots (POWER_OFF,
the default of `ur-rtde-sim`). Rates are judged by the spacing of the controller timestamps,
never by wall-clock time.

    python ur-rtde/interop/ur_rtde_interop.py [HOST]
"""
import sys
import time

import dashboard_client
import rtde_control
import rtde_receive

HOST = sys.argv[1] if len(sys.argv) > 1 else "127.0.0.1"
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def read_for(rr, seconds):
    """(timestamp, actual_q) samples, one per new controller timestamp."""
    out = []
    end = time.time() + seconds
    last = None
    while time.time() < end:
        t = rr.getTimestamp()
        if t != last:
            out.append((t, rr.getActualQ()))
            last = t
        time.sleep(0.0005)
    return out


def wait_mode(rr, mode, seconds=10.0):
    end = time.time() + seconds
    while time.time() < end and rr.getRobotMode() != mode:
        time.sleep(0.02)
    return rr.getRobotMode()


rr = rtde_receive.RTDEReceiveInterface(HOST)
check(rr.isConnected(), "RTDEReceiveInterface connected")
check(rr.getRobotMode() == 3, f"boots POWER_OFF (robot_mode {rr.getRobotMode()})")

# A program before the power-on sequence is refused: ur_rtde's upload never starts.
try:
    rtde_control.RTDEControlInterface(HOST)
    check(False, "RTDEControlInterface refused while POWER_OFF")
except RuntimeError as e:
    check("Failed to start control script" in str(e), f"RTDEControlInterface refused while POWER_OFF ({e})")

db = dashboard_client.DashboardClient(HOST)
db.connect()
db.powerOn()
check(wait_mode(rr, 5) == 5, "dashboard power on: IDLE after the power-on delay")
db.brakeRelease()
check(wait_mode(rr, 7) == 7, "dashboard brake release: RUNNING")
samples = read_for(rr, 2.0)
ts = [t for t, _ in samples]
check(len(ts) > 50, f"received {len(ts)} distinct timestamps in 2 s")
steps = [round((b - a) / 0.002, 6) for a, b in zip(ts, ts[1:])]
check(all(s >= 1 and abs(s - round(s)) < 1e-6 for s in steps), "timestamps advance in whole steps of 0.002 s")
ones = sum(1 for s in steps if round(s) == 1)
check(ones >= 0.5 * len(steps), f"{ones}/{len(steps)} consecutive reads exactly 0.002 s apart")
check(len(samples[0][1]) == 6, "actual_q has 6 joints")
check(rr.getRobotMode() == 7, f"robot_mode RUNNING (got {rr.getRobotMode()})")
check(rr.getSafetyMode() == 1, f"safety_mode NORMAL (got {rr.getSafetyMode()})")

rc = rtde_control.RTDEControlInterface(HOST)
check(rc.isConnected(), "RTDEControlInterface connected")
check(rc.isProgramRunning(), "rtde_control program running")

# servoJ for one second: 250 targets every 4 ms moving joint 0 by +0.1 rad in total.
q0 = rr.getActualQ()
target = list(q0)
t_before = rr.getTimestamp()
moving = []
for i in range(250):
    t_start = rc.initPeriod()
    target[0] = q0[0] + 0.1 * (i + 1) / 250
    rc.servoJ(target, 0.0, 0.0, 0.004, 0.1, 300)
    if i % 25 == 0:
        moving.append(rr.getActualQ()[0])
    rc.waitPeriod(t_start)
time.sleep(0.2)  # the last servo target stays active: let the joint settle on it
rc.servoStop()
time.sleep(0.3)
q_after_servo = rr.getActualQ()
check(rr.getTimestamp() > t_before, "controller time advanced during servoJ")
check(any(abs(b - a) > 1e-6 for a, b in zip(moving, moving[1:])), "actual_q changed while servoJ ran")
check(abs(q_after_servo[0] - (q0[0] + 0.1)) < 1e-4, f"servoJ reached joint 0 target (err {q_after_servo[0] - (q0[0] + 0.1):.2e})")

# moveJ (blocking) to a target: the simulated joints reach it.
goal = [q0[0] - 0.3, q0[1] + 0.2, q0[2] - 0.2, q0[3] + 0.1, q0[4], q0[5] + 0.4]
ok = rc.moveJ(goal, 1.05, 1.4)
check(ok, "moveJ returned success")
q_end = rr.getActualQ()
err = max(abs(a - b) for a, b in zip(q_end, goal))
check(err < 1e-4, f"moveJ reached the target (max joint error {err:.2e})")

# speedJ then stopJ: the joint moves, then rests.
rc.speedJ([0.0, 0.0, 0.0, 0.0, 0.0, 0.2], 1.0, 0.002)
time.sleep(0.5)
rc.speedStop(5.0)
time.sleep(0.3)
q_sp = rr.getActualQ()
check(q_sp[5] - q_end[5] > 0.02, f"speedJ moved joint 5 by {q_sp[5] - q_end[5]:.3f} rad")
qd = rr.getActualQd()
check(max(abs(x) for x in qd) < 1e-6, "speedStop brought the joints to rest")

# A 1 rad servoJ jump: the controller makes a protective stop; unlock only after 5 s.
q_now = rr.getActualQ()
jump = list(q_now)
jump[0] += 1.0
rc.servoJ(jump, 0.0, 0.0, 0.004, 0.1, 300)
time.sleep(0.3)
check(rr.getSafetyMode() == 3, f"1 rad servoJ jump: protective stop (safety_mode {rr.getSafetyMode()})")
check(not rc.isProgramRunning(), "the protective stop stopped the program")
check(abs(rr.getActualQ()[0] - q_now[0]) < 0.05, "the jump was not executed")
try:
    db.unlockProtectiveStop()
    check(False, "unlock refused within 5 s")
except RuntimeError as e:
    check("5s" in str(e), f"unlock refused within 5 s ({e})")
time.sleep(5.2)
db.unlockProtectiveStop()
check(rr.getSafetyMode() == 1 or (time.sleep(0.1) or rr.getSafetyMode() == 1), "unlocked after 5 s: NORMAL")
db.closeSafetyPopup()
check(rc.reuploadScript(), "the control script runs again after the unlock")
time.sleep(0.1)
check(rc.isProgramRunning(), f"rtde_control program running again (safety_mode {rr.getSafetyMode()}, runtime_state {rr.getRuntimeState()})")

rc.stopScript()
time.sleep(0.2)
check(not rc.isProgramRunning(), "stopScript stopped the program")
rc.disconnect()
rr.disconnect()

print(f"{len(failures)} failed" if failures else "all interop checks passed")
print(f"interop: {0 if failures else 1} passed, {1 if failures else 0} failed")
sys.exit(1 if failures else 0)
