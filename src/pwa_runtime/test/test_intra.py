"""pwa_runtime.intra without ROS: which publisher hands over to which subscription, when DDS
still gets the message, how the DDS copies are recognised, late publishers, carry-over."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from pwa_runtime.intra import COPIES_MAX, IntraProcess, Reader


class Pub:
    """What IntraProcess uses of an rclpy Publisher."""

    def __init__(self, topic, msg_type=bytes, readers=0, durability='VOLATILE', depth=10):
        self.topic_name = topic
        self.msg_type = msg_type
        self.readers = readers
        self.qos_profile = SimpleNamespace(durability=SimpleNamespace(name=durability),
                                           depth=depth)
        self.dds = []

    def publish(self, msg):
        self.dds.append(msg)

    def get_subscription_count(self):
        return self.readers


class Sub:
    def __init__(self, topic, msg_type=bytes):
        self.topic_name = topic
        self.msg_type = msg_type


class Node:
    def __init__(self, *pubs):
        self._pubs = list(pubs)

    @property
    def publishers(self):
        yield from self._pubs

    def create_publisher(self, topic, readers=0):
        pub = Pub(topic, readers=readers)
        self._pubs.append(pub)
        return pub


def _loop(pubs, subs):
    """A bus over one node holding ``pubs`` and callbacks that log (sub index, message)."""
    got = []

    def logger(i):
        return lambda m: got.append((i, m))

    pairs = [(s, logger(i)) for i, s in enumerate(subs)]
    node = Node(*pubs)
    return IntraProcess([node], pairs), node, got


def test_a_message_goes_to_the_subscriptions_of_its_topic_and_type_and_not_to_dds():
    meas, cmd, other_type = Pub('/m', readers=2), Pub('/c', readers=1), Pub('/m', str)
    subs = [Sub('/m'), Sub('/c'), Sub('/m'), Sub('/x')]
    bus, _node, got = _loop([meas, cmd, other_type], subs)
    meas.publish(b'm0')
    cmd.publish(b'c0')
    assert bus.pending()
    assert bus.run(float('inf')) == 3 and not bus.pending()
    # loop order, each queue in publication order; nobody outside listens: no DDS write
    assert got == [(0, b'm0'), (1, b'c0'), (2, b'm0')]
    assert meas.dds == [] and cmd.dds == []
    assert bus.counts() == {'local_messages': 3, 'dds_copies_sent': 0,
                            'dds_copies_dropped': 0}
    other_type.publish('s')        # a topic of another type: DDS alone
    assert other_type.dds == ['s'] and not bus.pending()


def test_a_message_object_goes_through_dds_alone():
    status = Pub('/s', readers=1)
    bus, _node, got = _loop([status], [Sub('/s')])
    obj = object()
    status.publish(obj)
    assert status.dds == [obj] and not bus.pending() and bus.run(float('inf')) == 0


def test_a_reader_outside_the_loop_gets_the_dds_copy_and_the_loop_drops_its_own():
    meas = Pub('/m', readers=2)
    subs = [Sub('/m'), Sub('/m')]
    bus, _node, got = _loop([meas], subs)
    meas.readers = 3                      # `ros2 bag record` matched
    for i in range(3):
        meas.publish(b'm%d' % i)
    assert meas.dds == [b'm0', b'm1', b'm2']
    # copies on their way: the loop takes from DDS on every pass until they are in, so its
    # readers' DDS queues never fill behind the run (a recorder outside lost samples of
    # a fast run when they did)
    assert bus.copies_due()
    bus.run(float('inf'))
    assert [m for i, m in got if i == 0] == [b'm0', b'm1', b'm2']
    r = bus.reader(subs[0])
    # what DDS then delivers to the loop's readers: its copies are dropped, in order; a
    # message from another process with other bytes is not
    assert r.is_copy(b'm0') and r.is_copy(b'm1')
    assert not r.is_copy(b'foreign')
    assert r.is_copy(b'm2') and not r.is_copy(b'm2')   # once only
    assert bus.counts()['dds_copies_sent'] == 3 and bus.counts()['dds_copies_dropped'] == 3
    assert bus.copies_due()               # the second reader's copies are still due
    r1 = bus.reader(subs[1])
    assert all(r1.is_copy(b'm%d' % i) for i in range(3))
    assert not bus.copies_due()           # every copy came: no DDS take on every pass
    meas.readers = 2                      # the outside reader left: DDS is skipped again
    meas.publish(b'm3')
    assert meas.dds[-1] == b'm2'


def test_copies_of_two_writers_interleaved_are_each_dropped_once():
    r = Reader()
    r.copies.extend([b'a0', b'b0', b'a1', b'b1'])
    for raw in (b'b0', b'a0', b'b1', b'a1'):      # DDS orders per writer only
        assert r.is_copy(raw), raw
    assert not r.copies and r.copies_dropped == 4
    r.copies.extend(b'%d' % i for i in range(COPIES_MAX + 10))   # bounded memory
    assert len(r.copies) == COPIES_MAX


def test_a_callback_that_publishes_is_served_in_the_same_run():
    """A chain a -> b -> a inside one run() call, within its time budget."""
    a, b = Pub('/a', readers=1), Pub('/b', readers=1)
    got = []

    def on_a(m):
        got.append(('a', m))
        if len(got) < 6:
            b.publish(m + b'>')

    def on_b(m):
        got.append(('b', m))
        a.publish(m + b'>')

    bus = IntraProcess([Node(a, b)], [(Sub('/b'), on_b), (Sub('/a'), on_a)])
    a.publish(b'x')
    assert bus.run(float('inf')) == 7
    assert [t for t, _m in got] == ['a', 'b', 'a', 'b', 'a', 'b', 'a']
    assert got[-1] == ('a', b'x>>>>>>')
    # a budget already spent: one round, the rest stays queued for the next pass
    got.clear()
    a.publish(b'y')
    assert bus.run(0.0, clock=lambda: 1.0) == 1 and bus.pending()


def test_a_publisher_created_later_is_handed_over_and_close_restores_everything():
    node = Node()
    got = []
    bus = IntraProcess([node], [(Sub('/c'), got.append)])
    late = node.create_publisher('/c')                  # the controller's, at step 0
    late.publish(b'c0')
    bus.run(float('inf'))
    assert got == [b'c0'] and late.dds == []
    bus.close()
    assert 'publish' not in vars(late) and 'create_publisher' not in vars(node)
    late.publish(b'c1')
    assert late.dds == [b'c1'] and got == [b'c0']


def test_a_rebuilt_bus_keeps_what_the_old_one_held():
    meas = Pub('/m', readers=2)
    s0 = Sub('/m')
    got = []
    bus = IntraProcess([Node(meas)], [(s0, lambda m: got.append(('s0', m)))])
    meas.publish(b'm0')                  # queued, not yet served
    s1 = Sub('/m')                       # a participant subscribes late: the loop rebuilds
    bus = IntraProcess([Node(meas)], [(s0, lambda m: got.append(('s0', m))),
                                      (s1, lambda m: got.append(('s1', m)))], bus)
    meas.publish(b'm1')
    bus.run(float('inf'))
    assert got == [('s0', b'm0'), ('s0', b'm1'), ('s1', b'm1')]
    assert bus.counts()['local_messages'] == 3


def test_a_rebuilt_bus_keeps_the_history_and_gives_it_to_a_late_reader_of_the_loop():
    """A transient-local topic: what DDS never got stays held across a rebuild, and a
    subscription of the loop that joins late gets it first, as DDS gives a late
    transient-local reader the writer's history."""
    pub = Pub('/m', readers=1, durability='TRANSIENT_LOCAL', depth=2)
    s0, s1 = Sub('/m'), Sub('/m')
    got = []
    node = Node(pub)
    bus = IntraProcess([node], [(s0, lambda m: got.append(('s0', m)))])
    for i in range(3):
        pub.publish(b'm%d' % i)
    bus.run(float('inf'))
    pub.readers = 2                      # the late reader's DDS subscription is matched
    bus = IntraProcess([node], [(s0, lambda m: got.append(('s0', m))),
                                (s1, lambda m: got.append(('s1', m)))], bus)
    pub.publish(b'm3')
    bus.run(float('inf'))
    assert [m for r, m in got if r == 's0'] == [b'm0', b'm1', b'm2', b'm3']
    assert [m for r, m in got if r == 's1'] == [b'm1', b'm2', b'm3']   # depth 2, then new
    assert pub.dds == [] and bus.counts()['dds_copies_sent'] == 0
    pub.readers = 3                      # and a reader outside: the held history goes out
    bus.outside()
    assert pub.dds == [b'm2', b'm3']


@pytest.mark.parametrize('raw', [b'', bytearray(b'x')])
def test_only_bytes_are_handed_over(raw):
    """A bytearray (or anything not ``bytes``) takes rclpy's own path."""
    pub = Pub('/m', readers=1)
    bus, _node, got = _loop([pub], [Sub('/m')])
    pub.publish(raw)
    bus.run(float('inf'))
    if type(raw) is bytes:
        assert got == [(0, raw)] and pub.dds == []
    else:
        assert got == [] and pub.dds == [raw]


def test_a_reader_outside_that_joins_later_gets_the_transient_local_history():
    """What DDS would have kept for a late joiner (depth 3 here) is written once a reader
    outside the loop appears: between messages (the loop's DDS poll) or before the next."""
    for join_between in (True, False):
        pub = Pub('/m', readers=1, durability='TRANSIENT_LOCAL', depth=3)
        sub = Sub('/m')
        got = []
        bus = IntraProcess([Node(pub)], [(sub, got.append)])
        for i in range(5):
            pub.publish(b'%d' % i)                # nobody outside: no DDS write
        bus.outside()
        assert pub.dds == []
        pub.readers = 2                           # `ros2 bag record` started mid-run
        if join_between:
            bus.outside()
            assert pub.dds == [b'2', b'3', b'4']
        pub.publish(b'5')
        assert pub.dds == [b'2', b'3', b'4', b'5']
        bus.run(float('inf'))
        assert got == [b'%d' % i for i in range(6)]    # the loop's reader: once each
        r = bus.reader(sub)
        assert all(r.is_copy(b'%d' % i) for i in range(2, 6)) and not r.copies
    volatile = Pub('/c', readers=1)               # volatile (/clock): nothing held
    bus = IntraProcess([Node(volatile)], [(Sub('/c'), got.append)])
    volatile.publish(b'c0')
    volatile.readers = 2
    bus.outside()
    assert volatile.dds == []


def test_the_executor_path_drops_the_copies_too():
    """rclpy's executor (its passes for parameter services) takes from the same
    subscriptions and calls ``sub.callback``: a DDS copy must not reach it either."""
    got = []
    sub = Sub('/m')
    sub.callback = got.append
    pub = Pub('/m', readers=2)                    # one reader outside
    bus = IntraProcess([Node(pub)], [(sub, got.append)])
    pub.publish(b'm0')
    bus.run(float('inf'))
    sub.callback(b'm0')                           # the executor took the DDS copy
    sub.callback(b'foreign')
    assert got == [b'm0', b'foreign']
    bus.close()
    assert sub.callback == got.append


def test_a_subscription_that_wants_message_objects_is_served_by_dds():
    """A non-raw subscription of the loop (a test peer's, rclpy-style callbacks) counts as a
    reader outside: DDS writes the message, and the raw readers drop their copies."""
    pub = Pub('/m', readers=2)
    raw_sub, obj_sub = Sub('/m'), Sub('/m')
    obj_sub.raw = False
    bus, _node, got = _loop([pub], [raw_sub, obj_sub])
    assert bus.reader(obj_sub) is None and bus.reader(raw_sub) is not None
    pub.publish(b'm0')
    bus.run(float('inf'))
    assert got == [(0, b'm0')] and pub.dds == [b'm0']
    assert bus.reader(raw_sub).is_copy(b'm0')
