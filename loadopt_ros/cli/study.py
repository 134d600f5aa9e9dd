"""``loadopt study STUDY.yaml --output OUT.parquet`` and ``loadopt study plot OUT.parquet
--output DIR``: studies over many tasks on Ray (the verb lives with its package,
``loadopt_ros.study.cli``; Ray and pyarrow are imported only when it runs)."""

from ..study.cli import add_parser, run

__all__ = ["add_parser", "run"]
