"""``--conf-file dherbench.zoo.herplus``: HER+ with DDPG or TD3 on the Fetch tasks, DQN on Dy-Snake.

(``dherbench.zoo`` explains the entries.)
"""

from . import Entries

hyperparams = Entries(__name__)
