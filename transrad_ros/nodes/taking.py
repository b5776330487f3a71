"""A subscription taken on a thread of its own, outside the executor.

A wake of rclpy's executor costs 0.3-0.5 ms of Python on this machine, holding the GIL: at
1 kHz odometry a third of a core, and the GIL the solver's thread and the recorders wait
for. A subscription in a :class:`TakenElsewhere` callback group is never waited on by an
executor (the group lets none run its callbacks); a :class:`Taker` waits on that one
subscription, as rclpy's ``wait_for_message`` does, and calls the subscription's callback
with each message, in order. Timers, services and parameters stay with the executor.
"""
import threading

from rclpy.callback_groups import CallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

#: [ns] Longest wait before the thread looks whether it should stop.
POLL_NS = 100_000_000


class TakenElsewhere(CallbackGroup):
    """A callback group no executor runs: its subscription is taken by a `Taker`."""

    def can_execute(self, entity) -> bool:
        return False

    def beginning_execution(self, entity) -> bool:
        return False

    def ending_execution(self, entity) -> None:
        pass


class Taker:
    """Take a subscription's messages on a thread of its own and call its callback with each.

    Parameters
    ----------
    subscription : rclpy.subscription.Subscription
        Created with ``callback_group=TakenElsewhere()``, and a callback that takes the
        message (its CDR bytes for a raw subscription) and its info dict: it is called on
        the taker's thread.
    context : rclpy.context.Context
        Its node's context.
    on_error : callable
        ``on_error(error)``, once, if taking or the callback fails while the context is
        still valid; the thread then stops.
    """

    def __init__(self, subscription, context, on_error):
        self._subscription, self._context, self._on_error = subscription, context, on_error
        self._stopping = False
        self._thread = threading.Thread(target=self._take, daemon=True,
                                        name=f'take:{subscription.topic_name}')

    def start(self) -> None:
        """Start taking messages."""
        self._thread.start()

    def stop(self) -> None:
        """Stop taking, within `POLL_NS`; idempotent. The message being handled is finished."""
        self._stopping = True
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join()

    def _take(self):
        sub = self._subscription
        try:
            with self._context.handle:          # one wait set for all wakes: 15 us a wake
                wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, self._context.handle)
            while not self._stopping:
                with self._context.handle, sub.handle:
                    wait_set.clear_entities()
                    wait_set.add_subscription(sub.handle)
                    wait_set.wait(POLL_NS)
                    while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                        sub.callback(*taken)
                        if self._stopping:
                            return
        except Exception as error:  # noqa: B902 - shutting down, or reported
            if not self._stopping and self._context.ok():
                self._on_error(error)
