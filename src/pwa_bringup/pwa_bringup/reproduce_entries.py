"""Studies of the thesis that pwa_bringup contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract.
"""

from pwa_plant.reproduce_api import Entry

ENTRIES: list[Entry] = []
