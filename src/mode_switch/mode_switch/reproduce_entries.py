"""Studies of the thesis that mode_switch contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract.
"""

from pwa_plant.reproduce_api import Entry

ENTRIES: list[Entry] = []
