import math
import threading
import time

import numpy as np
import pytest

import stir
from conftest import cli, csv_rows, same_but_wall


def test_bulk_ratio_is_one_within_4_sigma():
    # λ ≫ a in open space: D → D_bulk (the bulk limit, exact value 1).
    r = stir.drr(beta=2, lam=1e6, samples=1e6)
    assert r.ratio_stderr is not None and 0 < r.ratio_stderr < 0.01
    assert abs(r.ratio - 1.0) < 4 * r.ratio_stderr, (r.ratio, r.ratio_stderr)
    assert r.samples == 1_000_000
    assert r.d == pytest.approx(r.ratio * r.d_bulk, rel=1e-12)


def test_result_fields_and_lag_contributions():
    r = stir.drr(beta=2, lam=100, bc="periodic", box=500, exclusion=1, samples=2e5, seed=3)
    assert isinstance(r.lag_ratios, np.ndarray) and r.lag_ratios.shape == (r.chain,)
    assert r.chain > 0 and r.lag_ratios_stderr.shape == (r.chain,)
    # ratio = single run + correlation correction, the correction being the lags' sum.
    assert r.ratio == pytest.approx(r.single_run_ratio + r.correlation_ratio, abs=1e-12)
    assert r.correlation_ratio == pytest.approx(float(np.sum(r.lag_ratios)), abs=1e-12)
    assert r.bc == "periodic" and r.box == 500 and r.lam == 100 and r.seed == 3
    assert r.wall_s > 0
    assert all(math.isfinite(x) for x in (r.ratio, r.d, r.d_bulk, r.single_run_ratio))


@pytest.mark.parametrize(
    "kw, flags",
    [
        (dict(beta=2, lam=100, bc="periodic", box=500, samples=2e5, seed=7),
         ["--beta", "2", "--lambda", "100", "--bc", "periodic", "--box", "500",
          "--samples", "2e5", "--seed", "7"]),
        (dict(beta=-1.5, lam=30, bc="antipodal", box=80, exclusion=0.5, samples=65536,
              run_law="exponential", tumble="cos:0.3", seed=11),
         ["--beta=-1.5", "--lambda", "30", "--bc", "antipodal", "--box", "80",
          "--exclusion", "0.5", "--samples", "65536", "--run-law", "exponential",
          "--tumble", "cos:0.3", "--seed", "11"]),
        (dict(lam="40um", radius="1um", speed="20um/s", density="1e9/ml", samples=1e5),
         ["--lambda", "40um", "--radius", "1um", "--speed", "20um/s",
          "--density", "1e9/ml", "--samples", "1e5"]),
    ],
)
def test_bitwise_equal_to_the_cli(stir_bin, kw, flags):
    r = stir.drr(**kw)
    out = cli(stir_bin, "drr", *flags, "--csv", "--quiet")
    [a] = csv_rows(out)
    [b] = csv_rows(r.csv)
    same_but_wall(a, b)
    # And the attributes are those numbers.
    assert float(a["ratio"]) == r.ratio and float(a["d"]) == r.d
    assert float(a["ratio_stderr"]) == r.ratio_stderr


def test_threads_change_no_bit():
    a = stir.drr(beta=2, lam=50, bc="periodic", box=300, samples=1e5, threads=1)
    b = stir.drr(beta=2, lam=50, bc="periodic", box=300, samples=1e5, threads=2)
    assert (a.ratio, a.ratio_stderr, a.d) == (b.ratio, b.ratio_stderr, b.d)
    assert np.array_equal(a.lag_ratios, b.lag_ratios)


def test_rel_error_stop():
    r = stir.drr(beta=2, lam=100, rel_error=0.02, seed=5)
    assert r.d_stderr / r.d <= 0.02


@pytest.mark.parametrize(
    "kw, words",
    [
        (dict(lam=-3), ["lam = -3", "> 0"]),
        (dict(beta=float("nan")), ["beta"]),
        (dict(bc="sphere"), ["bc", "periodic"]),
        (dict(bc="periodic"), ["box"]),
        (dict(samples=1.5), ["samples"]),
        (dict(samples=0), ["samples"]),
        (dict(exclusion=-1), ["exclusion"]),
        (dict(tumble="gauss:3"), ["tumble"]),
        (dict(run_law="infinite"), ["run_law", "infinite"]),
        (dict(threads=-1), ["threads"]),
        (dict(lam="40 parsecs", radius="1um", speed="20um/s"), ["lam"]),
    ],
)
def test_bad_input_raises_scene_error_naming_the_keyword(kw, words):
    with pytest.raises(stir.SceneError) as e:
        stir.drr(**kw)
    assert isinstance(e.value, ValueError)
    msg = str(e.value)
    assert msg.startswith("stir.drr(): ") and "\n" not in msg
    for w in words:
        assert w in msg, msg


def test_too_much_work_is_refused_before_any_work():
    t0 = time.monotonic()
    with pytest.raises(stir.TooMuchWork) as e:
        stir.drr(beta=2, lam=100, samples=1e13)
    assert "force=True" in str(e.value)
    assert time.monotonic() - t0 < 1.0


def test_progress_callback_sees_every_block():
    calls = []
    r = stir.drr(beta=2, lam=100, samples=2e6, threads=1, progress=lambda d, t: calls.append((d, t)))
    assert calls, "the callback was never called"
    done, total = calls[-1]
    assert total > 0 and done == total
    assert all(d0 <= d1 for (d0, _), (d1, _) in zip(calls, calls[1:]))
    assert r.samples == 2_000_000


def test_an_exception_in_the_progress_callback_stops_the_call():
    def boom(done, total):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        stir.drr(beta=2, lam=100, samples=1e9, force=True, threads=1, progress=boom)


def test_two_threads_at_once_both_progress_and_python_runs_meanwhile():
    # The GIL is released: two calls overlap in time and a pure-Python thread keeps counting.
    kw = dict(beta=2, lam=100, bc="periodic", box=400, samples=1.5e5, threads=1)
    spans, results = {}, {}
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    def call(i):
        t0 = time.monotonic()
        results[i] = stir.drr(seed=i + 1, **kw)
        spans[i] = (t0, time.monotonic())

    counter = threading.Thread(target=count)
    counter.start()
    ticks_before = ticks[0]
    ts = [threading.Thread(target=call, args=(i,)) for i in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    stop.set()
    counter.join()
    (a0, a1), (b0, b1) = spans[0], spans[1]
    assert max(a0, b0) < min(a1, b1), "the two calls did not overlap"
    assert ticks[0] - ticks_before > 50, "Python code did not run during the calls"
    # Each is what it would be alone.
    alone = stir.drr(seed=1, **kw)
    assert results[0].ratio == alone.ratio and results[0].d_stderr == alone.d_stderr


def test_warnings_say_when_the_estimate_cannot_be_trusted():
    # A tumble correlation still 0.53 after the automatic chain's 64 lags: the D is low.
    r = stir.drr(tumble="cos:-0.99", samples=4096)
    assert len(r.warnings) == 1 and "needs about 917 lags" in r.warnings[0], r.warnings
    # Every run excluded (a box smaller than the exclusion radius): 0 ± 0 is no measurement.
    # 4096 chains of 30 runs: the mixing bound stops the chain at 15 lags at λ/L = 1/3.
    r = stir.drr(bc="periodic", box=3, exclusion=10, lam=1, samples=4096)
    assert r.ratio == 0 and any("every one of the 122880 runs" in w for w in r.warnings)
    # Runs far shorter than ε: the radial draws reach past ε, so this is a measurement.
    r = stir.drr(lam=1e-8, samples=4096)
    assert r.ratio > 0 and r.ratio_stderr < 0.1 * r.ratio and r.warnings == []
    # A converged estimate has none.
    assert stir.drr(samples=4096).warnings == []
    # A tumble law that never decorrelates is refused with an automatic chain.
    with pytest.raises(stir.SceneError, match="never decorrelate"):
        stir.drr(tumble="angle:180", samples=4096)
