import pytest

from tests.sim_vehicle.helpers import Gcs, SimProcess, free_port


@pytest.fixture
def sim_gcs(request):
    """Factory: start a simulator sending (udpout) to a fresh pymavlink GCS; both stopped after."""
    made = []

    def make(*args: str, count: int = 1, sysid: int = 255):
        gcs = Gcs(free_port(), sysid=sysid)
        sim = SimProcess("--connect", f"udpout:127.0.0.1:{gcs.port}", *args, count=count)
        made.append((sim, gcs))
        assert gcs.recv("HEARTBEAT", 10) is not None
        return sim, gcs

    yield make
    for sim, gcs in made:
        sim.stop()
        gcs.close()
