"""The lockstep's link: a delivery schedule computed by driving the link object itself."""

import numpy as np

from rps_vehicle_emu.link.delay import FixedDelay
from rps_sim.schedule import ScheduleReader, drive


def test_fixed_delay_schedule_is_send_plus_delay_in_order():
    send = np.array([k * 0.01 for k in range(50)])
    sch = drive(FixedDelay(0.25), send)
    assert sch.packet.tolist() == list(range(50))
    assert np.array_equal(sch.deliver_t_s, send + 0.25)


def test_reader_hands_out_each_delivery_once_at_its_time():
    sch = drive(FixedDelay(0.1), np.array([0.0, 0.05, 0.1]))
    r = ScheduleReader(sch)
    assert r.due(0.09) == []
    assert [p for _, p in r.due(0.1)] == [0]  # delivered at exactly its time (round-off allowed)
    assert r.next_s() == 0.15000000000000002
    assert [p for _, p in r.due(1.0)] == [1, 2]
    assert r.due(2.0) == [] and r.next_s() is None
