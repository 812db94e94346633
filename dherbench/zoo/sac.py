"""``--conf-file dherbench.zoo.sac``: DHER with SAC on the Fetch tasks (``dherbench.zoo``)."""

from . import Entries

hyperparams = Entries(__name__)
