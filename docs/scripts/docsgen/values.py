"""Values a recipe returns: text with the raw numbers behind its printed digits."""

import math
import re

# A number as it is printed in the pages: 4.2545, -0.03, 1.2e-5, 1024, −1.76 (a typographic
# minus), 128 in 128², 1.665 in 1.665i. Not part of a word (n5, x0, B8).
NUMBER = re.compile(
    r"(?<![A-Za-z_\d.])[-−]?\d+(?:\.\d+)?(?:[eE][-+−]?\d+)?"
    r"(?:(?=i(?![A-Za-z_\d]))|(?![A-Za-z_\d]|\.\d))"  # 1.665i is 1.665 (an imaginary part)
)

_OPEN, _MID, _CLOSE = "\x00", "\x01", "\x02"


def num(value, fmt=".3g", minus="−"):
    """`value` printed with `fmt`, remembering the raw value for the check.

    The printed text may hold one number only (use two calls for "a ± b"). A negative number
    takes the typographic minus of the pages' prose unless `minus="-"`."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        raise ValueError(f"num: no finite value to print ({value!r})")
    text = format(value, fmt)
    if text.startswith("-") and float(text) == 0:
        text = text[1:]  # no "-0"
    if minus != "-":
        text = text.replace("-", minus, 1) if text.startswith("-") else text
    if len(NUMBER.findall(text)) != 1:
        raise ValueError(f"num: {text!r} ({fmt}) does not print as one number")
    return f"{_OPEN}{float(value)!r}{_MID}{text}{_CLOSE}"


def sci(x, digits=1):
    """2e-4 / 2.15e-4 style: `digits` significant digits, no padded exponent."""
    m, e = f"{x:.{digits - 1}e}".split("e")
    shown = m.replace("-", "−", 1)  # num prints a negative mantissa with the typographic minus
    return num(x, f".{digits - 1}e").replace(f"{shown}e{e}", f"{shown}e{int(e)}")


def pm(value, err, fmt=".4f", err_fmt=".2g"):
    """"value ± err", each with its raw value."""
    return f"{num(value, fmt)} ± {num(err, err_fmt)}"


def wall(value, fmt=".3g"):
    """A measured time (or a ratio of times) printed in a text: written, never compared."""
    text = format(value, fmt)
    return f"{_OPEN}nan{_MID}{text}{_CLOSE}"


def timings(text):
    """`text` as printed, each of its numbers marked as a timing (a bench's table, whose sizes
    are labels of its rows): written, never compared."""
    return NUMBER.sub(lambda m: f"{_OPEN}nan{_MID}{m.group()}{_CLOSE}", text)


def has_timing(raws):
    """Whether a decoded text holds a timing (a number `wall` printed)."""
    return any(r is not None and math.isnan(r) for r in raws)


def decode(text):
    """(plain text, [raw value or None for each printed number, in order])."""
    plain, raws = [], []
    pos = 0
    for m in re.finditer(f"{_OPEN}([^{_MID}]*){_MID}([^{_CLOSE}]*){_CLOSE}", text):
        lit = text[pos : m.start()]
        plain.append(lit)
        raws.extend(None for _ in NUMBER.finditer(lit))
        plain.append(m.group(2))
        raws.append(float(m.group(1)))
        pos = m.end()
    lit = text[pos:]
    plain.append(lit)
    raws.extend(None for _ in NUMBER.finditer(lit))
    out = "".join(plain)
    if len(NUMBER.findall(out)) != len(raws):
        raise ValueError(f"a printed number runs into its neighbour in {out!r}")
    return out, raws


def parse(token):
    return float(token.replace("−", "-"))


def unit(token):
    """One unit in the last printed digit of `token` (1 for an integer)."""
    t = token.replace("−", "-").lstrip("-")
    mant, _, exp = t.lower().partition("e")
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 10.0 ** (-decimals) * 10.0 ** (int(exp) if exp else 0)


def skeleton(text):
    return NUMBER.sub("#", text.replace("−", "-"))


def compare(documented, text, raws):
    """None when `documented` states what (`text`, `raws`) says to its printed precision,
    else the reason it does not."""
    if skeleton(documented) != skeleton(text):
        return "the text around the numbers differs"
    for tok, new_tok, raw in zip(NUMBER.findall(documented), NUMBER.findall(text), raws):
        if raw is not None and math.isnan(raw):
            continue  # a timing
        new = parse(new_tok) if raw is None else raw
        old = parse(tok)
        if raw is None and tok.replace("−", "-") != new_tok.replace("−", "-"):
            return f"{tok} is now {new_tok}"
        # half a unit in the last printed digit, and a hair for the binary representation
        if abs(old - new) > 0.5 * unit(tok) * (1 + 1e-9) + 1e-12 * abs(new):
            return f"{tok} is now {new!r} (printed {new_tok}; stated precision ±{0.5 * unit(tok):g})"
    return None
