"""Faults inside a plant and Ctrl-C, through Python: the fault-injecting
plant (``kind = "faulty"``) gives a ``capsimo.PlantError`` naming the call
and the time while the interpreter lives on, and a ``KeyboardInterrupt``
reaches the caller of a long run within about a second."""

import os
import signal
import threading
import time

import pytest

import capsimo
from conftest import ROOT


def faulty(tmp_path, kind, after_s, slow_s=0.02):
    path = tmp_path / f"{kind}.toml"
    path.write_text(
        f'kind = "faulty"\nwraps = "{ROOT / "plants" / "compact-combined.toml"}"\n\n'
        f'[fault]\nkind = "{kind}"\nafter_s = {after_s}\nslow_s_per_call = {slow_s}\n'
    )
    return path


@pytest.mark.parametrize(
    "kind, says",
    [("panic", "panicked in `advance` at t = "), ("nan", "`fuel_flow` = NaN at t = ")],
)
def test_a_faulty_plant_is_a_python_exception_and_the_interpreter_lives_on(tmp_path, kind, says):
    plant = faulty(tmp_path, kind, 30.0)
    with pytest.raises(capsimo.PlantError, match="t = ") as err:
        capsimo.simulate(plant, "nedc")
    assert says in str(err.value)
    # Still alive, and a healthy simulation works.
    run = capsimo.simulate(ROOT / "plants" / "compact-combined.toml", "nedc")
    assert run is not None


@pytest.fixture
def sigint_raises():
    """Python's own SIGINT handler for the test: an interpreter started in the
    background by a shell without job control (`cmd &` in a script) inherits
    SIGINT as ignored and installs none, and the signal below would then be
    lost and the slow map generation run for hours."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_keyboard_interrupt_reaches_the_caller_of_a_long_map_generation(tmp_path, sigint_raises):
    plant = faulty(tmp_path, "slow", 0.0)
    out = tmp_path / "maps.h5"
    # SIGINT to this process after 1 s, as Ctrl-C would send it.
    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        capsimo.generate_maps(plant, output=out)
    took = time.monotonic() - start
    timer.cancel()
    assert took < 4.0, f"stopped only after {took:.1f} s"
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]
