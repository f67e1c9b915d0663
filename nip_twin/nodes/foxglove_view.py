"""``ros2 run nip_twin foxglove_view``: the nip live in Foxglove (issue 24).

A Foxglove WebSocket server (the ``foxglove-sdk`` package; its protocol's subprotocol is
``foxglove.sdk.v1``) that a Foxglove client opens as "Foxglove WebSocket" at
``ws://HOST:PORT``. The node subscribes, in its namespace, to the simulator's or a plant
adapter's ``state`` (``nip_twin_msgs/NipState``) and ``state_batch`` (``NipStateBatch``) and
to the monitor's ``vibration_status``, and serves JSON channels (JSON Schema, SI units unless
the field name says otherwise; log time = the message's header stamp):

===================  ============================================================================
channel              fields
===================  ============================================================================
``/live/signal``     ``x1_minus_x2_m``, ``x1_m``, ``force_N``: the measured signal, every
                     ``signal_every``-th sample
``/live/envelope``   ``measured_amplitude``, ``predicted_cycle`` (the twin's limit-cycle amplitude),
                     ``noise_floor``, ``amplitude_ratio``, ``snr_db``, ``signal_unit``
``/live/regime``     ``regime`` (VibrationStatus.REGIME_*), ``regime_name``, ``level``, ``message``,
                     ``predicted_stable``
``/live/margins``    ``thickness_mm``, ``critical_thickness_mm``, ``margin_mm`` (± distance to the
                     critical thickness, nip_twin.trend.thickness_margin_m), ``speed_mpm``,
                     ``nearest_stable_speed_mpm``, ``stability_margin_per_s``
``/live/marks``      ``mark_spacing_mm``, ``marks_per_rev_roll1/2``, ``marks_closeness_roll1/2``,
                     ``marks_close_roll`` (nip_twin.web_marks; docs/monitor.md)
===================  ============================================================================

Parameters (read-only): ``host`` (default ``127.0.0.1``: loopback only; another address
exposes the view to that network, logged as a warning), ``port`` (default 8765, 0: any free
port), ``signal_every`` (default 1). Off unless started: no other node starts it.
Layouts: config/foxglove/live.json (this node) and config/foxglove/recording.json (a bag of
the recorder opened in Foxglove).
"""

from __future__ import annotations

import json
import sys

import rclpy
from rclpy.executors import ExternalShutdownException

from nip_twin.jsonout import finite
from nip_twin.monitor import Regime
from nip_twin.nodes._descriptors import CheckedNode, declare_node_parameters
from nip_twin.nodes._startup import create_node
from nip_twin.params import ParameterError
from nip_twin.trend import thickness_margin_m
from nip_twin_msgs.msg import NipState, NipStateBatch, VibrationStatus

__all__ = ["FoxgloveViewNode", "CHANNELS", "PARAMETERS", "SUBPROTOCOL", "status_records", "main"]

#: the WebSocket subprotocol foxglove-sdk's server speaks
SUBPROTOCOL = "foxglove.sdk.v1"

#: name -> (default, description, range)
PARAMETERS = {
    "host": ("127.0.0.1", "address the WebSocket server listens on (default loopback only)", None),
    "port": (8765, "TCP port of the WebSocket server (0: any free port)", (0, 65535)),
    "signal_every": (1, "publish every n-th sample of the measured signal", (1, 100000)),
}

_NUM = {"type": ["number", "null"]}
_STR = {"type": "string"}
#: channel -> JSON Schema properties
CHANNELS = {
    "/live/signal": {"x1_minus_x2_m": _NUM, "x1_m": _NUM, "force_N": _NUM},
    "/live/envelope": {"measured_amplitude": _NUM, "predicted_cycle": _NUM, "noise_floor": _NUM,
                       "amplitude_ratio": _NUM, "snr_db": _NUM, "signal_unit": _STR},
    "/live/regime": {"regime": {"type": "integer"}, "regime_name": _STR, "level": {"type": "integer"},
                     "message": _STR, "predicted_stable": {"type": "boolean"}},
    "/live/margins": {"thickness_mm": _NUM, "critical_thickness_mm": _NUM, "margin_mm": _NUM,
                      "speed_mpm": _NUM, "nearest_stable_speed_mpm": _NUM, "stability_margin_per_s": _NUM},
    "/live/marks": {"mark_spacing_mm": _NUM, "marks_per_rev_roll1": _NUM, "marks_per_rev_roll2": _NUM,
                    "marks_closeness_roll1": _NUM, "marks_closeness_roll2": _NUM, "marks_close_roll": _STR},
}


def _num(v) -> float | None:
    return finite(float(v))                      # JSON has no NaN: null


def status_records(m) -> dict:
    """``/live/*`` records (channel -> dict) of one VibrationStatus (any object with its fields)."""
    margin = thickness_margin_m(m.operating_thickness, m.critical_thickness, bool(m.predicted_stable))
    return {
        "/live/envelope": {"measured_amplitude": _num(m.measured_amplitude),
                           "predicted_cycle": _num(m.limit_cycle_amplitude), "noise_floor": _num(m.noise_floor),
                           "amplitude_ratio": _num(m.amplitude_ratio), "snr_db": _num(m.snr_db),
                           "signal_unit": str(m.signal_unit)},
        "/live/regime": {"regime": int(m.regime), "regime_name": Regime.NAMES.get(int(m.regime), str(m.regime)),
                         "level": int(m.level), "message": str(m.message),
                         "predicted_stable": bool(m.predicted_stable)},
        "/live/margins": {"thickness_mm": _num(1e3 * m.operating_thickness),
                          "critical_thickness_mm": _num(1e3 * m.critical_thickness),
                          "margin_mm": _num(1e3 * margin), "speed_mpm": _num(60.0 * m.operating_speed),
                          "nearest_stable_speed_mpm": _num(60.0 * m.nearest_stable_speed),
                          "stability_margin_per_s": _num(m.stability_margin)},
        "/live/marks": {"mark_spacing_mm": _num(1e3 * m.mark_spacing),
                        "marks_per_rev_roll1": _num(m.marks_per_rev_roll1),
                        "marks_per_rev_roll2": _num(m.marks_per_rev_roll2),
                        "marks_closeness_roll1": _num(m.marks_closeness_roll1),
                        "marks_closeness_roll2": _num(m.marks_closeness_roll2),
                        "marks_close_roll": str(m.marks_close_roll)},
    }


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class FoxgloveViewNode(CheckedNode):
    """See the module docstring."""

    def __init__(self, node_name: str = "foxglove_view", **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        declare_node_parameters(self, PARAMETERS)
        self.refuse_unknown_overrides()
        import foxglove

        g = lambda n: self.get_parameter(n).value  # noqa: E731
        host, port = str(g("host")), int(g("port"))
        if not host.strip():
            raise ParameterError("parameter 'host' = '' is not allowed: an address such as 127.0.0.1")
        self._every = int(g("signal_every"))
        self._count = 0
        try:
            self.server = foxglove.start_server(name=f"nip_twin {self.get_fully_qualified_name()}",
                                                host=host, port=port)
        except Exception as exc:  # noqa: BLE001 - the SDK's error types are not public
            raise ParameterError(f"cannot serve on {host}:{port}: {exc}") from None
        self.port = int(self.server.port)
        self.channels = {
            topic: foxglove.Channel(topic, message_encoding="json", schema=foxglove.Schema(
                name=topic.strip("/").replace("/", "_"), encoding="jsonschema",
                data=json.dumps({"type": "object", "properties": props}).encode()))
            for topic, props in CHANNELS.items()}
        self.create_subscription(NipState, "state", self._on_state, 100)
        self.create_subscription(NipStateBatch, "state_batch", self._on_batch, 10)
        self.create_subscription(VibrationStatus, "vibration_status", self._on_status, 10)
        if host not in ("127.0.0.1", "localhost", "::1"):
            self.get_logger().warning(f"serving on {host}: the live view is open to that network")
        self.get_logger().info(f"Foxglove live view on ws://{host}:{self.port} ({SUBPROTOCOL})")

    def _log(self, topic: str, record: dict, t_ns: int) -> None:
        self.channels[topic].log(record, log_time=max(0, t_ns))

    def _on_state(self, m: NipState) -> None:
        self._count += 1
        if (self._count - 1) % self._every == 0:
            self._log("/live/signal", {"x1_minus_x2_m": _num(m.x1 - m.x2), "x1_m": _num(m.x1),
                                       "force_N": _num(m.contact_force)}, _stamp_ns(m.header.stamp))

    def _on_batch(self, m: NipStateBatch) -> None:
        t0, h = _stamp_ns(m.header.stamp), float(m.sample_period)
        for i, (x1, x2, f) in enumerate(zip(m.x1, m.x2, m.contact_force)):
            self._count += 1
            if (self._count - 1) % self._every == 0:
                self._log("/live/signal", {"x1_minus_x2_m": _num(x1 - x2), "x1_m": _num(x1), "force_N": _num(f)},
                          t0 + int(round(i * h * 1e9)))

    def _on_status(self, m: VibrationStatus) -> None:
        t = _stamp_ns(m.header.stamp)
        for topic, record in status_records(m).items():
            self._log(topic, record, t)

    def close(self) -> None:
        self.server.stop()


def main(args=None) -> int:
    rclpy.init(args=args)
    node = create_node("foxglove_view", FoxgloveViewNode)
    if node is None:
        return 2
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for step in (node.close, node.destroy_node, rclpy.try_shutdown):
            try:
                step()
            except Exception as exc:  # noqa: BLE001 - report, finish the others
                print(f"foxglove_view: {getattr(step, '__name__', step)} failed at shutdown: "
                      f"{type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
