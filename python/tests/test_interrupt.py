import os
import signal
import threading
import time

import pytest

import stir


def interrupt_after(seconds: float) -> threading.Timer:
    """SIGINT to this process after `seconds` (as Ctrl-C in a terminal or a notebook)."""
    t = threading.Timer(seconds, os.kill, (os.getpid(), signal.SIGINT))
    t.start()
    return t


def test_ctrl_c_interrupts_drr_within_a_second():
    timer = interrupt_after(0.5)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        # ≈ hours of work (stopped after the blocks in flight).
        stir.drr(beta=2, lam=100, bc="periodic", box=500, samples=1e9, force=True)
    timer.join()
    assert time.monotonic() - t0 < 1.5


def test_ctrl_c_interrupts_the_engine_within_a_second():
    scene = stir.Scene.from_toml(
        """
version = 1
name = "long"
[swimmer]
beta = 2.0
run = { law = "fixed", length = 40.0 }
[domain]
bc = "periodic"
box = 100.0
[suspension]
swimmers = 100
[tracers]
count = 10
[effects]
far_field = { exclusion = 1.0 }
[measure.msd]
duration = 2000.0
realizations = 100000
"""
    )
    timer = interrupt_after(0.5)
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        stir.run(scene, force=True)
    timer.join()
    assert time.monotonic() - t0 < 1.5


def test_a_call_after_an_interrupt_is_whole():
    timer = interrupt_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        stir.drr(beta=2, lam=100, samples=1e9, force=True)
    timer.join()
    a = stir.drr(beta=2, lam=100, samples=1e5)
    assert a.samples == 100_000
