"""What runs the book rather than the robot.

- :mod:`~attainment_lite.booktools.chapters`: the chapters of ``_toc.yml``, their
  execution by papermill at CI or full sizes, and the HTML build;
- :mod:`~attainment_lite.booktools.claims`: the numbers a chapter states, glued into
  its prose and checked by its test;
- :mod:`~attainment_lite.booktools.scorecard`: the paper's claims beside the chapters' numbers;
- :mod:`~attainment_lite.booktools.build`: ``make book`` (every stale chapter at full size, then the HTML);
- :mod:`~attainment_lite.booktools.cache`: the keys that say which executed chapters are still fresh;
- :mod:`~attainment_lite.booktools.download`: the executed chapter as a reader downloads it;
- :mod:`~attainment_lite.booktools.diagrams`: the book map drawn in the intro;
- :mod:`~attainment_lite.booktools.tables`: numbers in tables as a reader reads them;
- :mod:`~attainment_lite.booktools.sphinx_ext`: a Sphinx extension for the HTML build.

The science modules never import this package; it imports them.
"""

from .chapters import (BookError, build_book, ci_parameters, execute_chapter, has_code, has_parameters_cell,
                       read_chapter, reads_other_chapters, stage_executed_book, toc_chapters)

__all__ = ["BookError", "toc_chapters", "read_chapter", "ci_parameters", "has_code", "has_parameters_cell",
           "reads_other_chapters", "execute_chapter", "stage_executed_book", "build_book"]
