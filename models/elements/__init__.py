"""Damper elements: hysteresis models (Bouc-Wen, Dahl, LuGre) and static friction laws."""

from models.elements.bouc_wen import BoucWenDamper, bouc_wen_rate
from models.elements.dahl import DahlDamper, dahl_rate
from models.elements.lugre import LuGreDamper, lugre_rate, stribeck_curve

DamperModel = BoucWenDamper | DahlDamper | LuGreDamper

__all__ = [
    "BoucWenDamper",
    "DahlDamper",
    "DamperModel",
    "LuGreDamper",
    "bouc_wen_rate",
    "dahl_rate",
    "lugre_rate",
    "stribeck_curve",
]
