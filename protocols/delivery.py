"""Messages of acknowledged delivery (the protocol itself is `ltlswarm.protocols.rendezvous`).

`DeliveryTag` rides beside a reliably sent message (as its Zenoh attachment, so the payload
stays the plain message every reader knows); `DeliveryAck` goes back on `ack/<sender>`.
"""

from __future__ import annotations

from typing import Annotated

from ltlswarm.protocols.schema import Id, Message, MessageError, Range, Seconds, message

SeqNo = Annotated[int, Range(0, None)]


@message("delivery_tag")
class DeliveryTag(Message):
    """Carried beside a reliably sent message (a Zenoh attachment): who, to whom, which."""

    sender: Id  # the sending actor
    to: Id  # the addressed peer (the only one that acknowledges)
    epoch: Id  # the sender's outbox incarnation (a new one restarts the channel)
    seq: SeqNo  # 1, 2, ... per channel
    base: SeqNo  # lowest seq the sender still holds unacknowledged
    sent_at: Seconds  # when it was first offered
    attempt: int = 1  # 1 for the first transmission

    def check(self) -> None:
        if self.seq < 1 or self.base < 1 or self.base > self.seq:
            raise MessageError(
                "base", f"need 1 <= base <= seq, got base={self.base} seq={self.seq}"
            )
        if self.attempt < 1:
            raise MessageError("attempt", "must be >= 1")


@message("delivery_ack")
class DeliveryAck(Message):
    """A peer acknowledges every message of one channel up to `upto` (cumulative)."""

    sender: Id  # the acknowledging peer
    to: Id  # the original sender
    epoch: Id  # the channel incarnation acknowledged
    upto: SeqNo  # every seq <= upto is delivered (0: nothing yet)
    time: Seconds  # when
