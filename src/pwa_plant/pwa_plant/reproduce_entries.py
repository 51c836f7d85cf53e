"""Studies of the thesis that pwa_plant contributes to ``reproduce``.

See pwa_plant.reproduce_api for the contract.
"""

from pwa_plant.hydraulics.studies import ENTRIES as _HYDRAULICS
from pwa_plant.pwa.studies import ENTRIES as _PWA
from pwa_plant.reproduce_api import Entry

ENTRIES: list[Entry] = [*_PWA, *_HYDRAULICS]
