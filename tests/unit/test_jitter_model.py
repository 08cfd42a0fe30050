"""The ZOH/DAC's jitter (hapticfmu.models.latency and ZohDac's jitter parameters): the generator
is splitmix64 to the bit, its laws have the frequencies they say, a jitter that draws no
latency is the plain DAC bit for bit, and each command reaches the output when an independent
write-out of its arrival says, in order, restored by the model's state."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hapticfmu.models import ZohDac, ZohDac6, snapshot
from hapticfmu.models.latency import GAMMA, TWO_POINT, extra_latency, splitmix64

H = 1e-4


def numpy_splitmix64(seed: int, count: int) -> list[int]:
    """splitmix64 written again over numpy's wrapping uint64 arithmetic."""
    with np.errstate(over="ignore"):
        z = np.uint64(seed) + np.arange(1, count + 1, dtype=np.uint64) * np.uint64(GAMMA)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return [int(v) for v in z ^ (z >> np.uint64(31))]


def test_the_generator_is_splitmix64():
    # Vigna's splitmix64.c seeded with 1234567: its first five outputs
    assert [splitmix64(1234567, n) for n in range(5)] == [
        6457827717110365317, 3203168211198807973, 9817491932198370423,
        4593380528125082431, 16408922859458223821]
    assert [splitmix64(2**31 - 1, n) for n in range(300)] == numpy_splitmix64(2**31 - 1, 300)


def test_the_laws_draw_what_they_say():
    draws, n = [], 0
    for _ in range(6000):
        j, n = extra_latency(0, 5, 0.5, 3, n)
        draws.append(j)
    counts = np.bincount(draws, minlength=6)
    assert len(counts) == 6 and np.all(np.abs(counts / 6000 - 1 / 6) < 0.02)
    late = [extra_latency(TWO_POINT, 7, 0.1, 3, k)[0] for k in range(6000)]
    assert set(late) == {0, 7} and abs(late.count(7) / 6000 - 0.1) < 0.015


def drive(model, u, start: int = 0) -> list[float]:
    out = []
    for k, x in enumerate(u, start):
        out.append(model.outputs(k * H, (x,))[0])
        model.advance(k * H, H, (x,))
    return out


def inputs(count: int = 400, held: int = 1) -> list[float]:
    values = np.random.default_rng(5).normal(size=count // held)
    return [float(v) for v in np.repeat(values, held)]


def dac(**changes) -> ZohDac:
    model = ZohDac(dataclasses.replace(ZohDac.Params(), **changes))
    model.reset(0.0)
    return model


@pytest.mark.parametrize("plain", [{}, {"delay": 3}, {"delay": 1, "bits": 6, "limit": 1.0},
                                   {"Ts": 3 * H, "delay": 2}])
def test_a_jitter_that_draws_no_latency_is_the_plain_dac_bit_for_bit(plain):
    u = inputs()
    never_late = {"jitter": 4, "jitter_distribution": TWO_POINT, "jitter_late": 0.0}
    assert drive(dac(**plain, **never_late), u) == drive(dac(**plain), u)


def expected(u, period: int, delay: int, most: int, seed: int) -> list[float]:
    """The output at each sample: the newest command whose arrival has come, each command
    taken at m P and arriving at max(m P + delay + j_m, the previous arrival)."""
    arrivals, last, n = [], 0, 0
    for m in range(0, len(u), period):
        j, n = extra_latency(0, most, 0.5, seed, n)
        last = max(m + delay + j, last)
        arrivals.append((last, u[m]))
    out = []
    for k in range(len(u)):
        arrived = [value for at, value in arrivals if at <= k]
        out.append(arrived[-1] if arrived else 0.0)
    return out


@pytest.mark.parametrize(("period", "delay", "most"), [(10, 0, 5), (10, 3, 9), (4, 1, 9)])
def test_each_command_arrives_after_its_latency_in_order(period, delay, most):
    u = inputs(held=period)
    got = drive(dac(jitter=most, delay=delay, command_period=period, jitter_seed=11), u)
    assert got == expected(u, period, delay, most, 11)
    if most > period:  # draws that would overtake: each arrival holds back, none is lost
        changes = [k for k in range(1, len(got)) if got[k] != got[k - 1]]
        assert len(changes) < len(u) // period - 1


def test_the_seed_picks_the_sequence_and_the_state_restores_it():
    u = inputs(held=10)
    one = dict(jitter=6, command_period=10, jitter_seed=1)
    assert drive(dac(**one), u) == drive(dac(**one), u)
    assert drive(dac(**one), u) != drive(dac(**{**one, "jitter_seed": 2}), u)
    model = dac(**one)
    drive(model, u[:137])
    saved = snapshot.save(model)
    rest = drive(model, u[137:], 137)
    other = dac(**one)
    drive(other, u[:50])
    snapshot.load(other, saved)
    assert drive(other, u[137:], 137) == rest


def test_six_axes_take_their_own_jitter():
    six = ZohDac6(dataclasses.replace(ZohDac6.Params(), jitter_y=3, jitter_seed_y=4))
    six.reset(0.0)
    one = dac(jitter=3, jitter_seed=4)
    u = inputs(60)
    for k, x in enumerate(u):
        y = six.outputs(k * H, (x,) * 6)
        assert y[1] == one.outputs(k * H, (x,))[0] and y[0] == x
        six.advance(k * H, H, (x,) * 6)
        one.advance(k * H, H, (x,))
