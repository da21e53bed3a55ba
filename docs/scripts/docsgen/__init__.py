"""Regenerates the numbers, tables and pictures of docs/ and the README from the engine.

Every generated value sits between two HTML comments in the Markdown, which render as
nothing:

    ... the peak reaches <!-- gen:blowup.cons.rho_max -->527.6<!-- /gen --> at t = 2.53 ...

A *recipe* (docsgen/pages/*.py) runs the engine's CLI with the exact scene, initial condition
and resolution the page states, and returns the text of each key. `regen.py write` puts the
texts into the pages (and the pictures into docs/img); `regen.py check` recomputes them and
fails when a documented number has moved beyond its stated precision (half a unit in its last
printed digit). The texts carry the raw values (see `num`), so a check compares the digits a
page prints against the unrounded number the engine gives now.
"""
