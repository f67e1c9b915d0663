"""A parameter file written by the calibration (``nip-twin fit`` → FitResult.to_parameter_file)
is taken by the simulator and the monitor as it is (``--params-file``), as real processes."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="needs the ROS environment (./dev test)")

import numpy as np  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from ros_helpers import unique_namespace  # noqa: E402

from nip_twin.fit import Dataset, fit  # noqa: E402
from nip_twin.integrator import NipIntegrator  # noqa: E402
from nip_twin.params import NipParameters  # noqa: E402
from nip_twin.synthetic_plant import far_parameters  # noqa: E402


@pytest.fixture(scope="module")
def fitted_file(tmp_path_factory):
    """A real fit (c_e and the contact coefficient of a far-from-default nip, 1 s at 2.5 kHz)."""
    plant = far_parameters(speed_mpm=486.0)
    integ = NipIntegrator(plant, 1e-4, initial=(2e-5, 0.0, 0.0, 0.0), record_every=4)
    first, run = integ.current_sample(), integ.advance_steps(2500 * 4)
    t = np.concatenate([first.t, run.t])
    rng = np.random.default_rng(1)
    sig = {q: np.concatenate([getattr(first, q), getattr(run, q)]) + rng.normal(0, 2e-7, t.size)
           for q in ("x1", "x2")}
    base = far_parameters(speed_mpm=486.0, relaxation_fraction=0.03, contact_coefficient_N_per_m3=1.8e7)
    res = fit([Dataset(t, sig, speed_mps=plant.speed_mps)], base,
              free=["relaxation_fraction", "contact_coefficient_N_per_m3"], undetermined="warn")
    path = tmp_path_factory.mktemp("fit") / "fitted.yaml"
    res.to_parameter_file(path)
    return path, NipParameters.from_yaml(path)


def test_simulator_and_monitor_take_the_fitted_file(launch, probe, fitted_file):
    from nip_twin_msgs.msg import OperatingPoint

    path, fitted = fitted_file
    assert fitted.relaxation_fraction == pytest.approx(0.035, rel=0.02)      # the fit did its job
    ns = unique_namespace("fitted")
    sim = launch("simulator", "--params-file", str(path), "-r", f"__ns:={ns}", name="sim_fitted")
    mon = launch("monitor", "--params-file", str(path), "-r", f"__ns:={ns}",
                 "-p", "operating_point_source:=parameters", "-p", "duration_s:=2.0", name="mon_fitted")
    got = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    probe.node.create_subscription(OperatingPoint, f"{ns}/operating_point", got.append, latched)
    probe.spin_until(lambda: got, 60.0, "the simulator's operating point")
    op = got[-1]
    assert op.speed == pytest.approx(fitted.speed_mps) and op.held == fitted.hold
    assert op.nominal_force == pytest.approx(fitted.static_force_N, rel=1e-9)
    assert op.delay == pytest.approx(fitted.delay_s, rel=1e-9)
    probe.spin_until(lambda: not mon.alive(), 90.0, "the monitor to stop after duration_s")
    assert mon.proc.returncode == 0, mon.output()[-2000:]
    line = [ln for ln in mon.output().splitlines() if ln.startswith("monitor: nip ")]
    assert line and "at 486 m/min, 1 mm" in line[0], mon.output()[-2000:]
    assert sim.alive(), sim.output()[-2000:]
