"""Reproduction of the paper: one recipe per figure or table, a runner, and the validation report.

``sskt reproduce fig9 --quick`` runs one recipe; ``sskt reproduce all --quick --out DIR`` runs them all
(resumable) and writes ``DIR/report.html`` and ``DIR/report.md``. Recipe ids (a contract): fig1,
fig2a, fig2b, fig3, fig4, fig5, table2, fig6, fig7, fig8, fig9, h-exact, corrected.
Each recipe folder holds its PNG, the CSV of every plotted point, the resolved DEM cases
(``cases/*.toml``) and ``result.json`` (keys :data:`~sskt.reproduce.core.RESULT_KEYS`).
"""

from .core import RECIPES, RESULT_KEYS, SIZES, Context
from .runner import ORDER, recipe_ids, run_all, run_recipe

#: The recipe ids, in the order ``sskt reproduce all`` runs them (the paper's, "corrected" last).
RECIPE_IDS = ORDER

__all__ = ["RECIPES", "RECIPE_IDS", "RESULT_KEYS", "SIZES", "Context", "recipe_ids", "run_all", "run_recipe"]
