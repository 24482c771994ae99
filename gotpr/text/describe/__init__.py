"""Seeded English descriptions of map cells, in tiers, with their ground truth.

Public API: :func:`generate_descriptions` for a city's cells (a cell's rows do not
depend on which other cells are described: every row is seeded by its own identity).

The everyday-word list (``gotpr.text.describe.lexicon``) is private to this
package and deliberately not re-exported: parsing and matching code must never
see it, or the ``paraphrased`` tier would measure nothing.
"""

from gotpr.text.describe.generator import (
    TIERS,
    DescribeError,
    generate_descriptions,
    row_seed,
)

__all__ = ["TIERS", "DescribeError", "generate_descriptions", "row_seed"]
