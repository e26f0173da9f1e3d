"""
Middleware events of the node's topics, polled instead of waited on.

rclpy gives every subscription and publisher event handlers (incompatible QoS, incompatible type,
and message lost when asked for) and adds each one to the wait set of EVERY executor pass: a few
microseconds each, per pass, for events that happen once in a node's life, if ever. The node
creates its endpoints without them (:data:`SUBSCRIPTION_EVENTS_OFF`, :data:`PUBLISHER_EVENTS_OFF`)
and :class:`EventPoll` reads the same rcl events once per diagnostics period: a message loss is
counted, an incompatibility logged with rclpy's own text, at most a period late.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, List, Sequence, Tuple

from rclpy.event_handler import (
    PublisherEventCallbacks,
    QoSPublisherEventType,
    QoSSubscriptionEventType,
    SubscriptionEventCallbacks,
    UnsupportedEventTypeError,
)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.qos import qos_policy_name_from_kind

__all__ = [
    'MESSAGE_LOST',
    'INCOMPATIBLE_QOS',
    'INCOMPATIBLE_TYPE',
    'SUBSCRIPTION_EVENTS_OFF',
    'PUBLISHER_EVENTS_OFF',
    'PolledEvent',
    'EventPoll',
]

#: Messages the middleware lost before the subscription took them (subscriptions only).
MESSAGE_LOST = 'message_lost'
#: A matched endpoint with QoS policies that cannot talk to this one.
INCOMPATIBLE_QOS = 'incompatible_qos'
#: An endpoint on the same topic with another message type.
INCOMPATIBLE_TYPE = 'incompatible_type'

#: Event callbacks for ``create_subscription``: none, not even rclpy's default ones.
SUBSCRIPTION_EVENTS_OFF = SubscriptionEventCallbacks(use_default_callbacks=False)
#: Event callbacks for ``create_publisher``: none, not even rclpy's default ones.
PUBLISHER_EVENTS_OFF = PublisherEventCallbacks(use_default_callbacks=False)

_SUBSCRIPTION_EVENTS = (
    (MESSAGE_LOST, QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST),
    (INCOMPATIBLE_QOS, QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS),
    (INCOMPATIBLE_TYPE, QoSSubscriptionEventType.RCL_SUBSCRIPTION_INCOMPATIBLE_TYPE),
)
_PUBLISHER_EVENTS = (
    (INCOMPATIBLE_QOS, QoSPublisherEventType.RCL_PUBLISHER_OFFERED_INCOMPATIBLE_QOS),
    (INCOMPATIBLE_TYPE, QoSPublisherEventType.RCL_PUBLISHER_INCOMPATIBLE_TYPE),
)


@dataclass(frozen=True)
class PolledEvent:
    """
    Events of one kind on one endpoint since the last poll.

    ``topic``: the endpoint's resolved topic name; ``subscription``: the endpoint is a
    subscription (else a publisher); ``kind``: :data:`MESSAGE_LOST`, :data:`INCOMPATIBLE_QOS` or
    :data:`INCOMPATIBLE_TYPE`; ``count``: occurrences since the last poll; ``status``: rcl's status
    (``last_policy_kind`` for an incompatible QoS).
    """

    topic: str
    subscription: bool
    kind: str
    count: int
    status: Any = None

    def warning(self) -> str:
        """Return the warning rclpy's default callback logs for this event (or a count)."""
        if self.kind == INCOMPATIBLE_QOS:
            policy = qos_policy_name_from_kind(self.status.last_policy_kind)
            if self.subscription:
                return (
                    f"New publisher discovered on topic '{self.topic}', offering incompatible "
                    f'QoS. No messages will be received from it. Last incompatible policy: '
                    f'{policy}'
                )
            return (
                f"New subscription discovered on topic '{self.topic}', requesting incompatible "
                f'QoS. No messages will be sent to it. Last incompatible policy: {policy}'
            )
        if self.kind == INCOMPATIBLE_TYPE:
            return f"Incompatible type on topic '{self.topic}', no messages will be sent to it."
        return f'{self.count} message(s) lost by the middleware on {self.topic} (flood?)'


class EventPoll:
    """
    The rcl events of some endpoints, read when asked (never in an executor's wait set).

    ``events``: ``(topic, subscription, kind, event)`` tuples; ``event`` is an rcl event handle: a
    context manager whose ``take_event()`` returns the status since the last take, with
    ``total_count_change`` occurrences. Build them for endpoints with :meth:`for_endpoints`.
    """

    def __init__(self, events: Sequence[Tuple[str, bool, str, Any]]):
        self._events = list(events)

    @classmethod
    def for_endpoints(
        cls, subscriptions: Sequence[Any] = (), publishers: Sequence[Any] = ()
    ) -> 'EventPoll':
        """Create the events of each endpoint (an event the RMW does not support is skipped)."""
        events = []
        for endpoints, kinds, is_sub in (
            (subscriptions, _SUBSCRIPTION_EVENTS, True),
            (publishers, _PUBLISHER_EVENTS, False),
        ):
            for endpoint in endpoints:
                for kind, event_type in kinds:
                    try:
                        with endpoint.handle:
                            event = _rclpy.EventHandle(endpoint.handle, event_type)
                    except UnsupportedEventTypeError:
                        continue
                    events.append((endpoint.topic_name, is_sub, kind, event))
        return cls(events)

    @property
    def size(self) -> int:
        """Return the number of events polled."""
        return len(self._events)

    def poll(self) -> List[PolledEvent]:
        """Return the events that occurred since the last poll, in creation order."""
        out = []
        for topic, is_sub, kind, event in self._events:
            with event:
                status = event.take_event()
            count = int(getattr(status, 'total_count_change', 0) or 0)
            if count > 0:
                out.append(PolledEvent(topic, is_sub, kind, count, status))
        return out

    def destroy(self) -> None:
        """Release the events (before their endpoints are destroyed)."""
        for *_, event in self._events:
            event.destroy_when_not_in_use()
        self._events = []
