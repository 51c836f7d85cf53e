"""Studies of the thesis that pwa_controller contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract. The gain-design studies (issue 6) live in
``pwa_controller.design.studies``.
"""

from pwa_controller.design.studies import ENTRIES as _DESIGN
from pwa_plant.reproduce_api import Entry

ENTRIES: list[Entry] = [*_DESIGN]
