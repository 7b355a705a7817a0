"""pytest suite of the glis_rs wheel: ask/tell, the state file of `copaint pbo`, minimize,
and every rejection. Problems: the paper's box and the suite of glisp/bench/compare.py."""
import json
import math
import pathlib

import numpy as np
import pytest

import glis_rs

DATA = pathlib.Path(__file__).resolve().parent / "data"
PAPER = ([0.02, 0.3, 1.0], [0.1, 0.7, 1.5])


def paper3(t):
    u = (t[0] - 0.045) / 0.04
    v = (t[1] - 0.55) / 0.2
    w = (t[2] - 1.15) / 0.25
    return u * u + v * v + w * w + 0.5 * u * v - 0.3 * v * w


def camel(x):
    a, b = x[0], x[1]
    return (4 - 2.1 * a * a + a ** 4 / 3) * a * a + a * b + (-4 + 4 * b * b) * b * b


def pref(f, x, xbest, tol=1e-4):
    fa, fb = f(x), f(xbest)
    return -1 if fa < fb - tol else (1 if fa > fb + tol else 0)


def test_ask_tell_loop_improves_and_records_history():
    opt = glis_rs.GLISp(PAPER, names=["tau", "ks", "km"], budget=15, initial=6, seed=0)
    assert opt.best is None and opt.incumbent is None and opt.iteration == 2
    first = None
    while not opt.is_done:
        x = opt.ask()
        assert np.array_equal(opt.ask(), x)  # asking again: the same query
        assert opt.is_pending and x.shape == (3,)
        if first is None:
            first = opt.incumbent.copy()
        assert opt.phase == ("initial" if opt.iteration <= 6 else "active")
        opt.tell(pref(paper3, x, opt.incumbent))
    assert opt.samples.shape == (15, 3) and opt.phase is None
    # N̄ = 6 initial samples, then the recalibrations at the sample counts I
    assert [r for r in opt.recalibrations] and len(opt.recalibrations) <= 4
    assert len(opt.history) == 14
    assert opt.history[-1]["best"] == opt.best.tolist()
    assert paper3(opt.best) < paper3(first)
    lo, hi = map(np.array, PAPER)
    assert np.all(opt.samples >= lo) and np.all(opt.samples <= hi)


def test_answers_as_words_and_as_numbers_are_the_same():
    runs = []
    for words in (True, False):
        opt = glis_rs.GLISp(PAPER, budget=10, seed=4)
        while not opt.is_done:
            x = opt.ask()
            p = pref(paper3, x, opt.incumbent)
            opt.tell({-1: "Better", 0: "same", 1: "WORSE"}[p] if words else p)
        runs.append(opt.samples)
    assert np.array_equal(runs[0], runs[1])


def test_initialize_update_mirror_the_reference_package():
    opt = glis_rs.GLISp(PAPER, budget=8, seed=1)
    xbest, x = opt.initialize()
    assert np.array_equal(xbest, opt.incumbent) and np.array_equal(x, opt.ask())
    for _ in range(7):
        x = opt.update(pref(paper3, x, opt.xbest))
    assert opt.is_done and np.array_equal(x, opt.best)


def test_state_round_trip_continues_bit_identically(tmp_path):
    def run(reload_every):
        opt = glis_rs.GLISp(PAPER, names=["tau", "ks", "km"], budget=12, initial=5, seed=7)
        k = 0
        while not opt.is_done:
            x = opt.ask()
            if reload_every and k % reload_every == 0:
                opt.save(tmp_path / "s.json")
                opt = glis_rs.GLISp.load(tmp_path / "s.json")
            opt.tell(pref(paper3, x, opt.incumbent), feasible=k != 3)
            if reload_every:
                opt = glis_rs.GLISp.from_json(opt.to_json())
            k += 1
        return opt

    a, b = run(0), run(2)
    assert np.array_equal(a.samples, b.samples) and np.array_equal(a.best, b.best)
    assert a.epsilon == b.epsilon and b.names == ["tau", "ks", "km"]


def test_state_file_is_the_cli_format():
    opt = glis_rs.GLISp(PAPER, names=["tau", "ks", "km"], budget=15, initial=6, delta_e=0.5)
    opt.ask()
    doc = json.loads(opt.to_json())
    assert set(doc) == {"format_version", "names", "glis"}
    assert doc["format_version"] == glis_rs.STATE_FORMAT_VERSION == 1
    assert doc["glis"]["settings"]["budget"] == 15 and doc["glis"]["pending"] is True
    # a bare glis state loads too, with default names
    bare = glis_rs.GLISp.from_json(json.dumps(doc["glis"]))
    assert bare.names == ["x1", "x2", "x3"] and np.array_equal(bare.ask(), opt.ask())


def test_reads_a_state_file_written_by_copaint_pbo():
    """`copaint pbo init --state S --seed 3` then `pbo ask`, `pbo tell better` (the file in
    tests/data was written so by the CLI)."""
    opt = glis_rs.GLISp.load(DATA / "pbo_state_cli.json")
    assert opt.names == ["tau", "ks", "km"]
    assert len(opt.history) == 1 and opt.history[0]["preference"] == "better"
    assert opt.settings["seed"] == 3 and not opt.is_pending
    x = opt.ask()
    assert x.shape == (3,) and opt.iteration == 3


def test_infeasible_candidates_never_become_best():
    opt = glis_rs.GLISp(PAPER, budget=10, seed=2)
    infeasible = []
    while not opt.is_done:
        x = opt.ask()
        bad = x[2] > 1.25  # say the kinematics check rejects large k_m
        if bad:
            infeasible.append(x.copy())
        opt.tell("worse" if bad else pref(paper3, x, opt.incumbent), feasible=not bad)
    assert infeasible, "the test needs at least one infeasible candidate"
    assert all(not np.array_equal(opt.best, x) for x in infeasible)
    labels = [h["feasible"] for h in opt.history]
    assert labels.count(False) == len(infeasible)


def test_mark_incumbent_infeasible():
    opt = glis_rs.GLISp(([0.0], [1.0]), budget=5)
    with pytest.raises(glis_rs.GlispError, match="first comparison|first query|θ_1|pending"):
        opt.mark_incumbent_infeasible()
    first, _ = opt.initialize()
    opt.mark_incumbent_infeasible()
    opt.tell("worse")
    assert not np.array_equal(opt.best, first)


def test_minimize_on_the_suite():
    x, fx = glis_rs.minimize(camel, ([-2.0, -1.0], [2.0, 1.0]), budget=40, initial=10, seed=0)
    assert fx == pytest.approx(camel(x))
    assert fx < -0.9  # f* = -1.0316; 40 samples
    calls = []

    def counted(t):
        calls.append(1)
        return paper3(t)

    opt = glis_rs.GLISp(PAPER, budget=15, initial=6)
    best, fb = opt.minimize(counted)
    assert len(calls) == 15  # each tested set once (cached), plus none for the best
    assert fb == paper3(best) and opt.is_done


def test_minimize_labels_non_finite_values_infeasible():
    f = lambda x: math.nan if x[0] > 0.5 else (x[0] - 0.3) ** 2
    opt = glis_rs.GLISp(([0.0], [1.0]), budget=10, seed=5)
    best, fb = opt.minimize(f)
    assert best[0] <= 0.5 and math.isfinite(fb)
    assert any(not h["feasible"] for h in opt.history)


def test_rejections_raise_with_the_rust_message():
    with pytest.raises(glis_rs.GlispError, match="2 lower bounds but 1 upper bounds"):
        glis_rs.GLISp(([0.0, 0.0], [1.0]))
    with pytest.raises(glis_rs.GlispError, match="not below upper bound"):
        glis_rs.GLISp(([1.0], [0.0]))
    with pytest.raises(glis_rs.GlispError, match="unknown setting `maxevals`"):
        glis_rs.GLISp(PAPER, maxevals=20)
    with pytest.raises(glis_rs.GlispError, match="settings: `budget`|budget"):
        glis_rs.GLISp(PAPER, budget=1)
    with pytest.raises(glis_rs.GlispError, match="names: 2 names for 3 bounds"):
        glis_rs.GLISp(PAPER, names=["a", "b"])
    opt = glis_rs.GLISp(PAPER, budget=3, initial=2)
    with pytest.raises(glis_rs.GlispError, match="tell without a pending query"):
        opt.tell("better")
    opt.ask()
    for bad in ("maybe", 2, 0.5, True, None):
        with pytest.raises(glis_rs.GlispError, match="preference"):
            opt.tell(bad)
    assert opt.is_pending  # nothing changed
    opt.tell(-1)
    with pytest.raises(glis_rs.GlispError, match="already answered"):
        opt.tell(0)
    opt.ask()
    opt.tell(1)
    with pytest.raises(glis_rs.GlispError, match="budget exhausted"):
        opt.ask()
    with pytest.raises(glis_rs.GlispError, match="line 1, column"):
        glis_rs.GLISp.from_json("{not json")
    doc = json.loads(opt.to_json())
    doc["format_version"] = 9
    with pytest.raises(glis_rs.GlispError, match="`format_version` is 9, this build reads version 1"):
        glis_rs.GLISp.from_json(json.dumps(doc))
    with pytest.raises(OSError):
        glis_rs.GLISp.load("/nonexistent/state.json")


def test_a_nan_setting_names_its_key():
    with pytest.raises(glis_rs.GlispError, match="setting `delta_e`"):
        glis_rs.GLISp(([0.0], [1.0]), delta_e=float("nan"))


def test_minimize_labels_an_infeasible_first_incumbent():
    f = lambda x: math.nan if x[0] > 0.5 else (x[0] - 0.3) ** 2
    seeds = [s for s in range(40)
             if glis_rs.GLISp(([0.0], [1.0]), budget=10, seed=s).initialize()[0][0] > 0.5]
    assert seeds, "no seed draws theta_1 in the infeasible half"
    opt = glis_rs.GLISp(([0.0], [1.0]), budget=10, seed=seeds[0])
    best, fb = opt.minimize(f)
    assert best[0] <= 0.5 and math.isfinite(fb)


def test_stubs_name_every_public_item():
    stubs = (pathlib.Path(__file__).resolve().parents[1] / "glis_rs.pyi").read_text()
    for name in (n for n in dir(glis_rs.GLISp) if not n.startswith("_")):
        assert f"def {name}(" in stubs, f"GLISp.{name}"
    assert "def minimize(" in stubs and "class GlispError(ValueError)" in stubs


def test_restart_from_dim_is_the_default_in_four_dimensions_and_resumes(tmp_path):
    box = ([-1.0] * 4, [1.0] * 4)

    def ripple(t):
        return sum((v - 0.3) ** 2 + 0.1 * (1 - math.cos(8 * (v - 0.3))) for v in t)

    def run(cut=None, **given):
        opt = glis_rs.GLISp(box, budget=30, initial=8, seed=1, threads=1, **given)
        out = []
        while not opt.is_done:
            if cut is not None and len(opt.samples) == cut:
                opt.save(tmp_path / "s.json")
                opt = glis_rs.GLISp.load(tmp_path / "s.json")
            x = opt.ask()
            out.append(x.tolist())
            opt.tell(pref(ripple, x, opt.incumbent))
        return out, opt

    default, opt = run()
    assert opt.settings["restart_from_dim"] == 4
    off, opt_off = run(restart_from_dim=None)
    assert opt_off.settings.get("restart_from_dim") is None
    # The coordinate restart changes the 4-D sequence ...
    assert default != off
    # ... and a saved state reloads with it and continues as the run without the reload.
    resumed, _ = run(cut=20)
    assert resumed == default
