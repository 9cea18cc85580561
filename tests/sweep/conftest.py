"""One LocalCluster of two worker processes for every sweep test that needs one, and a quick deck."""

from __future__ import annotations

import logging

import pytest

# A mass on a spring with Coulomb friction: a switch (FSW) and an event in every run, a
# hundred steps, a position X that first reaches zero at a time the metrics can find.
DECK = """\
/MASS ON A SPRING WITH FRICTION
                  CON(M,X0,FF)
                  PAR(K)
          A     = (FRI-K*X)/M
          FRI   = FSW(V,FF,0.0,-FF)
          V     = INT(A,0.0)
          X     = INT(V,X0)
          DT    = 0.01
                  FIN(T,1.0)
                  OUT(T,X,V)
                  END
<EOR>
1.0       1.0       0.5
20.0
40.0
<EOF>
"""


@pytest.fixture(scope="session")
def friction_deck(tmp_path_factory):
    path = tmp_path_factory.mktemp("decks") / "friction.deck"
    path.write_text(DECK)
    return path


@pytest.fixture(scope="session")
def client():
    """A real cluster: two worker processes under nannies (a killed worker is restarted)."""
    distributed = pytest.importorskip("distributed")
    from mimic.sweep.execution import local_cluster

    with local_cluster(2, silence_logs=logging.ERROR) as cluster, distributed.Client(cluster) as c:
        yield c
