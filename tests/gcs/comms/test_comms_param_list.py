"""Parameter list download: the sans-IO machine over lossy in-memory links, and against the
emulator over real UDP."""

from __future__ import annotations

import pytest

from gcs.comms import Network
from gcs.comms.dialect import mavlink
from gcs.comms.lossy import Loss, simulate
from gcs.comms.params import REAL32, ParamList, encode
from gcs.errors import VehicleTimeout
from tests.gcs.helpers import free_udp_port


class ListVehicle:
    """Answers PARAM_REQUEST_LIST with every value and PARAM_REQUEST_READ by index."""

    deadline = None

    def __init__(self, n: int = 40, bytewise: bool = False, silent: bool = False):
        self.params = [(f"P{i:03d}", (i, 6) if i % 3 == 0 else (i * 0.5, REAL32))
                       for i in range(n)]  # fmt: skip
        self.bytewise, self.silent = bytewise, silent

    def _value(self, i: int):
        name, (value, ptype) = self.params[i]
        raw = encode(value, ptype, self.bytewise)
        return mavlink.MAVLink_param_value_message(name.encode(), raw, ptype, len(self.params), i)

    def handle(self, msg, now):
        if self.silent:
            return []
        if msg.get_type() == "PARAM_REQUEST_LIST":
            return [self._value(i) for i in range(len(self.params))]
        if msg.get_type() == "PARAM_REQUEST_READ" and msg.param_index >= 0:
            return [self._value(msg.param_index)]
        return []


@pytest.mark.parametrize("bytewise", [False, True])
def test_list_is_complete_and_decoded(bytewise):
    got = simulate(ParamList(1, bytewise=bytewise), ListVehicle(bytewise=bytewise))
    assert list(got) == [f"P{i:03d}" for i in range(40)]
    assert got["P003"].value == 3 and got["P004"].value == pytest.approx(2.0)


@pytest.mark.parametrize("seed", range(5))
def test_list_over_30_percent_loss_is_complete(seed):
    loss = Loss(drop=0.3, delay=(0.01, 0.05))
    got = simulate(ParamList(1), ListVehicle(n=120), loss, loss, seed=seed)
    assert len(got) == 120 and got["P119"].value == pytest.approx(59.5)


def test_silent_vehicle_ends_in_a_timeout_naming_what_arrived():
    with pytest.raises(VehicleTimeout, match="incomplete"):
        simulate(ParamList(1), ListVehicle(silent=True))


@pytest.mark.parametrize("autopilot", ["ardupilot", "px4"])
def test_list_from_the_emulator_over_udp(run, emulator, autopilot):
    async def main_():
        port = free_udp_port()
        async with Network() as net:
            await net.add_link(f"udpin:127.0.0.1:{port}")
            emulator(port, 1, autopilot)
            [v] = await net.wait_vehicles(1, timeout=20)
            table = await v.get_params()
            assert len(table) > 10
            assert {p.count for p in table.values()} == {len(table)}
            assert sorted(p.index for p in table.values()) == list(range(len(table)))
            name, default = (
                ("RTL_ALT", 1500) if autopilot == "ardupilot" else ("RTL_RETURN_ALT", 30)
            )
            assert table[name].value == pytest.approx(default)
            assert table[name].value == (await v.get_param(name)).value

    run(main_(), timeout=60)
