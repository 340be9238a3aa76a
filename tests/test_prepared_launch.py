"""navsim.runtime.PreparedLaunch: a kernel launched with a launch context built once gives exactly what the plain
Taichi call gives (environment and simulator), prepares again for other arrays, and falls back where it cannot."""


import numpy as np

from navsim.env.batch import BatchChannelEnv
from navsim.physics.simulator import BatchSimulator
from navsim.runtime import PreparedLaunch, active, ensure_init, serial_launch, ti


def _pair(**kwargs) -> tuple[BatchChannelEnv, BatchChannelEnv]:
    prepared = BatchChannelEnv("porto-sudeste", ["E08", "F04"], n_vessels=6, seed=4, **kwargs)
    plain = BatchChannelEnv("porto-sudeste", ["E08", "F04"], n_vessels=6, seed=4, **kwargs)
    plain._launch_step = plain._k.step  # Taichi's own argument handling every call
    return prepared, plain


def test_the_environment_steps_exactly_as_with_the_plain_call():
    prepared, plain = _pair(autoreset=True)
    rng = np.random.default_rng(0)
    assert np.array_equal(prepared.reset(seed=4), plain.reset(seed=4))
    ended = 0
    for _ in range(150):
        actions = rng.integers(0, 5, prepared.num_envs)
        a, b = prepared.step(actions), plain.step(actions)
        for x, y in zip(a[:4], b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        ended += int(a[2].sum() + a[3].sum())
    assert ended > 0  # episodes ended and restarted on the way
    np.testing.assert_array_equal(prepared.sim.state_numpy(), plain.sim.state_numpy())
    assert prepared._launch_step._launch not in (None, False)  # the prepared path ran, not the fallback


def test_the_simulator_advances_exactly_as_with_the_plain_call_and_after_new_arrays():
    sims = [BatchSimulator(5, "suezmax", depth_m=19.0, dt=2.0) for _ in range(2)]
    sims[1]._launch_advance = sims[1]._k.advance
    state = np.zeros((5, 7))
    state[:, 3] = 4.0
    state[:, 2] = np.linspace(0.0, 1.0, 5)
    for sim in sims:
        sim.set_state(state)
        sim.set_rudder_levels(np.array([-0.2, -0.1, 0.0, 0.1, 0.2]))
        sim.step(3)
        sim.advance(7.5)  # other substep count and step: the scalars are set per call
        sim.step(1)
    np.testing.assert_array_equal(sims[0].state_numpy(), sims[1].state_numpy())


def test_other_arrays_prepare_again_and_what_cannot_be_prepared_falls_back():
    ensure_init()

    @ti.kernel
    def scale(values: ti.types.ndarray(), factor: ti.f32):
        for i in range(values.shape[0]):
            values[i] *= factor

    launch = PreparedLaunch(scale)
    a, b = np.ones(4, np.float32), np.ones(4, np.float32)
    launch(a, 2.0)
    launch(a, 3.0)
    launch(b, 5.0)  # another array object: a new launch context
    np.testing.assert_array_equal(a, 6.0)
    np.testing.assert_array_equal(b, 5.0)
    strided = np.ones((4, 2), np.float32)[:, 0]  # not C-contiguous: Taichi's own call handles (or refuses) it
    launch = PreparedLaunch(scale)
    try:
        launch(strided, 2.0)
    except ValueError:
        pass
    assert launch._launch is False


def test_the_serial_loop_steps_exactly_as_the_parallel_one():
    parallel, serial = _pair(autoreset=True)
    parallel._launch_step = PreparedLaunch(parallel._k.step)
    serial._launch_step = PreparedLaunch(serial._k.step_serial)
    rng = np.random.default_rng(1)
    parallel.reset(seed=4)
    serial.reset(seed=4)
    for _ in range(100):
        actions = rng.integers(0, 5, parallel.num_envs)
        for x, y in zip(parallel.step(actions)[:4], serial.step(actions)[:4], strict=True):
            np.testing.assert_array_equal(x, y)
    assert serial_launch(1) and serial_launch(6) == (active().cpu_threads == 1)
