"""Fills numba's on-disk cache before the suite's processes start (tests/conftest.py).

On a fresh install no kernel is cached, and every process that meets a kernel first
compiles it: the Keppler stack takes ~30 s, the Giusti stack ~20 s, the compiled
plant's RK3 ~10 s. In the suite, the two xdist workers and the command-line,
notebook and LCM processes they start met the same kernels at the same time, and
cold-cache compiles were about 390 of the suite's 1000 CPU seconds (a warm cache:
620 s). Compiling each kernel once, here, in two processes side by side, and
loading it from the cache everywhere else, does the same work once.

Run as ``python numba_warmup.py FAMILY`` (``keppler`` or ``rest``): short runs of
the scenarios that reach every compiled kernel. The families are halves of about
equal compile time, not kinds of kernel: ``keppler`` takes the Keppler stacks and,
last, the blocks of several periods of a batch; ``rest`` the motor PD and Giusti
stacks, both plant modes, every compiled-plant scheme, the batches, the dynamics
core's API and the robot path's limit checks. It checks nothing; a failure here is
printed and the tests that need the kernel report it.
"""

import sys
import time
import warnings

import numpy as np

FAMILIES = {
    "keppler": ["keppler_hold", "keppler_hold_observer", "keppler_tracking"],
    "rest": ["hand_arm_move", "giusti_fast_fwd_idpb", "giusti_sawing_pdfc", "single_joint_step"],
}
VARIANTS = ({}, {"plant": "compiled"}, {"plant": "discrete"}, {"control_stack": "modular"})


def warm(family: str) -> None:
    from ej_drake.scenario import build_scenario, simulate
    from ej_drake.scenario.batch import build_batch, simulate_batch
    from ej_drake.scenario.changes import with_changes

    # Keppler's compiled-plant runs last: the plant's own kernels (RK3, the right-hand
    # side) are the "rest" family's, which compiles them in its first seconds, so
    # that here they load from the cache instead of being compiled twice side by side.
    order = [(name, changes) for name in FAMILIES[family] for changes in VARIANTS]
    if family == "keppler":
        order.sort(key=lambda item: item[1].get("plant") == "compiled")  # stable
    for name, changes in order:
        try:
            simulate(build_scenario(with_changes(name, **changes), duration=0.01), 0.01)
        except Exception as err:  # refused variants (contact, continuous control)
            print(f"numba warm-up: {name} {changes}: {str(err)[:100]}", file=sys.stderr)
    if family == "rest":
        copies = [with_changes("hand_arm_move", plant="compiled")] * 2
        simulate_batch(build_batch(copies, duration=0.01), 0.01)
        for scheme in ("semi_explicit_euler", "velocity_verlet", "leapfrog"):
            other = with_changes(copies[0], simulator__integration_scheme=scheme)
            simulate(build_scenario(other, duration=0.01), 0.01)
        # the dynamics core's API and the robot path's limit checks
        from ej_drake.controllers.model import ControllerModel
        from ej_drake.dynamics import api
        from ej_drake.hardware import safety

        tree = ControllerModel.from_robot("centauro_arm").tree
        q = np.zeros(tree.n)
        api.mass_matrix(tree, q)
        api.inverse_dynamics(tree, q, q, q)
        api.inverse_dynamics_derivatives(tree, np.zeros((5, tree.n)))
        u = np.zeros(3)
        safety._clamp_nb(u, u, 1.0, True, u + 1.0, u.copy())
        x = np.zeros(4 * 3)
        safety._inside_nb(x, 3, 3, x[:6] - 1.0, x[:6] + 1.0, u + 1.0)
    if family == "keppler":
        # Last, so that the plant and stack kernels they call are in the cache by
        # now (the "rest" family compiles them in its first half): the blocks of
        # several periods of a batch (closed_loop_block, batch_samples), ~9 s.
        blocks = [with_changes("hand_arm_move", plant="compiled", periods_per_update=10)] * 2
        simulate_batch(build_batch(blocks, duration=0.01), 0.01)


if __name__ == "__main__":
    warnings.filterwarnings("ignore")
    t0 = time.perf_counter()
    warm(sys.argv[1])
    print(f"numba warm-up ({sys.argv[1]}): {time.perf_counter() - t0:.1f} s")
