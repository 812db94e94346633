"""``--conf-file dherbench.zoo.sac_herplus``: HER+ with SAC on the Fetch tasks (``dherbench.zoo``)."""

from . import Entries

hyperparams = Entries(__name__)
