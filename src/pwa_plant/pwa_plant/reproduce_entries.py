"""Studies of the thesis that pwa_plant contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract.
"""

from pwa_plant.hydraulics.studies import ENTRIES as _HYDRAULICS
from pwa_plant.reproduce_api import Entry
from pwa_plant.thesis.studies import ENTRIES as _PWA

ENTRIES: list[Entry] = [*_PWA, *_HYDRAULICS]
