"""The registry of recipes: functions that run the engine and return the texts of keys."""

from dataclasses import dataclass, field


@dataclass
class Recipe:
    name: str  # page module . function
    fast: bool  # part of the CI subset
    func: object
    hours: bool = False  # hours of CPU: run only with --all or when --only names it
    keys: dict = field(default_factory=dict)  # filled when evaluated
    images: list = field(default_factory=list)  # (source, docs-relative target)
    commands: list = field(default_factory=list)
    seconds: float = 0.0


RECIPES = []


def recipe(fast=False, hours=False):
    """Registers `f(eng, out) -> None`, which fills `out.keys[key] = text` and may call
    `out.image(png, "img/NAME.png")`."""

    def deco(f):
        RECIPES.append(Recipe(f"{f.__module__.rsplit('.', 1)[-1]}.{f.__name__}", fast, f, hours))
        return f

    return deco


class Output:
    def __init__(self, rec):
        self.rec = rec
        self.keys = rec.keys

    def image(self, src, target):
        self.rec.images.append((src, target))
