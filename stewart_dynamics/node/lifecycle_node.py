"""
The managed (lifecycle) ``stewart_feedforward``: console script ``feedforward_lifecycle_node``.

Same node name, topics, parameters and logic as
:class:`~stewart_dynamics.node.node.FeedforwardNode` (it IS one, built on
``rclpy.lifecycle.Node``); only the moments differ (docs/node.md, "Managed node"):

* constructed: ``unconfigured``; the parameters are declared (overrides from the files and the
  command line, the start-up warnings logged) but not validated; no topic, no timer.
* ``configure``: the parameters are validated as one batch and the model built; a bad value fails
  the transition (back to ``unconfigured``) with the reason logged. Success creates the endpoints,
  the parameter callbacks and the /diagnostics timer.
* ``activate``: setpoints are computed and published on ``legs/*``. ``deactivate``: from the next
  callback on, nothing is published on ``legs/*``; every setpoint received (one per pose message,
  one per trajectory point) is counted as ``rejected.inactive`` in /diagnostics.
* ``cleanup`` and ``shutdown`` destroy the endpoints, callbacks and timer (back to
  ``unconfigured`` / ``finalized``).

Frames and units: those of the plain node (setpoints in ``base_frame`` R_b, SI).
"""

from __future__ import annotations

import sys
from typing import Any, Optional, Sequence

from rclpy.lifecycle import LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle import Node as LifecycleNode

from stewart_dynamics.feedforward.config import ALL_PARAMETERS, plain_value
from stewart_dynamics.feedforward.reasons import REJECT_INACTIVE
from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE
from stewart_dynamics.node.node import FeedforwardNode, run_feedforward_node, StartupError

__all__ = ['FeedforwardLifecycleNode', 'main']


class FeedforwardLifecycleNode(FeedforwardNode, LifecycleNode):
    """The managed ``stewart_feedforward`` node (see the module docstring)."""

    def __init__(self, argv: Optional[Sequence[str]] = None, **kwargs: Any):
        """Declare the parameters only (state ``unconfigured``); ``kwargs`` go to rclpy."""
        LifecycleNode.__init__(self, FEEDFORWARD_NODE, **kwargs)
        self._declare(argv, kwargs.get('cli_args'))
        self._active = False

    # transitions
    # ------------------------------------------------------------------------------------
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Validate the parameters, build the model, create the endpoints; FAILURE if invalid."""
        values = {s.name: plain_value(self.get_parameter(s.name).value) for s in ALL_PARAMETERS}
        try:
            config = self._build_config(values)
        except StartupError as exc:
            self._log.error(f'configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self._wire(config)
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Publish from now on."""
        self._active = True
        self._log.info('active: publishing on legs/*')
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Stop the outputs at once (the setpoints that follow count as ``inactive``)."""
        self._active = False
        self._log.info('inactive: nothing published on legs/*')
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Destroy the endpoints, callbacks and timer (back to ``unconfigured``)."""
        self._active = False
        self._unwire()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Release everything (``finalized``)."""
        self._active = False
        self._unwire()
        return TransitionCallbackReturn.SUCCESS

    # inputs while inactive
    # ------------------------------------------------------------------------------------
    def _on_part(self, part: str, msg: Any, info: Any) -> None:
        """Serve the part while active; else count a pose part as one ``inactive`` setpoint."""
        if self._active:
            super()._on_part(part, msg, info)
        elif part == 'pose':
            self._statistics.record_rejected(REJECT_INACTIVE, 'the node is not active')

    def _on_trajectory(self, msg: Any) -> None:
        """Serve the trajectory while active; else count each point as ``inactive``."""
        if self._active:
            super()._on_trajectory(msg)
            return
        for _ in msg.points:
            self._statistics.record_rejected(REJECT_INACTIVE, 'the node is not active')


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``feedforward_lifecycle_node`` (console script): 0 on SIGINT/SIGTERM."""
    return run_feedforward_node(FeedforwardLifecycleNode, args, __doc__)


if __name__ == '__main__':
    sys.exit(main())
