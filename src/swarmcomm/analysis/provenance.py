"""Where a report's numbers come from: the campaign, the runs that computed it, the versions.

:func:`from_database` gathers it from a results database; :func:`write_provenance` puts it in
the report folder (``provenance/campaign.yaml``, ``runs.csv``, ``versions.json``), and
:func:`provenance_lines` states it in the report's header, in three lines (the first also
says how the columns of a database that names metrics as an earlier schema did are read).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from swarmcomm.provenance import versions

__all__ = ["Provenance", "from_database", "write_provenance", "provenance_lines"]


@dataclass(frozen=True)
class Provenance:
    """The campaign definition (None for a bare results table), its database, its runs and
    the versions of this analysis; ``renamed``: each metric column that the database names
    otherwise than this version -> the name it is read as (a database of schema 1:
    ``PR_ever`` -> ``PR``, ``PR`` -> ``PR_end``,
    :attr:`swarmcomm.campaign.store.StoredCampaign.renamed`; empty when it names them alike)."""

    definition: dict[str, Any] | None = None
    database: str | None = None
    runs: pd.DataFrame = field(default_factory=pd.DataFrame)
    analysis: dict[str, str] = field(default_factory=versions)
    renamed: dict[str, str] = field(default_factory=dict)


def from_database(db_path: str | Path) -> Provenance:
    """The provenance of a campaign's results database."""
    from swarmcomm.campaign.store import read_campaign, run_history

    stored = read_campaign(db_path)
    definition = dict(stored.definition, seed=stored.seed, name=stored.name)
    # (a stand-in for the store, as the analysis tests use, may lack ``renamed``)
    return Provenance(definition, str(Path(db_path).resolve()), run_history(db_path),
                      renamed=dict(getattr(stored, "renamed", {})))


def write_provenance(folder: Path, prov: Provenance) -> None:
    """``provenance/`` in a report folder: campaign.yaml, runs.csv, versions.json."""
    import yaml

    out = folder / "provenance"
    out.mkdir(parents=True, exist_ok=True)
    if prov.definition is not None:
        (out / "campaign.yaml").write_text(yaml.safe_dump(prov.definition, sort_keys=False),
                                           encoding="utf-8")
    prov.runs.to_csv(out / "runs.csv", index=False)
    (out / "versions.json").write_text(json.dumps({"analysis": prov.analysis}, indent=2) + "\n",
                                       encoding="utf-8")


def provenance_lines(prov: Provenance) -> list[str]:
    """Three lines: the campaign, the runs that computed it, the analysis's versions."""
    a = prov.analysis
    analysed = (f"Analysed by swarmcomm {a['swarmcomm']} (code {a['code']}) with numpy "
                f"{a['numpy']}, numba {a['numba']}, statsmodels {a['statsmodels']}, Python "
                f"{a['python']} (provenance/versions.json).")
    if prov.definition is None:
        return ["Campaign: a results table given directly (no campaign definition).",
                "Computed by: unknown (no run history).", analysed]
    d = prov.definition
    campaign = (f"Campaign: {d.get('name')} (seed {d.get('seed')}, {d.get('trials')} trials "
                f"per cell; definition in provenance/campaign.yaml), database {prov.database}.")
    if prov.renamed:
        from swarmcomm.campaign.store import renamed_sentence

        campaign += f" Note: the database {renamed_sentence(prov.renamed)}."
    runs = prov.runs
    if len(runs):
        codes = sorted({c for c in runs["code"].fillna("") if c}) or ["not recorded"]
        computed = (f"Computed by: {len(runs)} run(s) from {runs['started'].iloc[0]} to "
                    f"{runs['finished'].iloc[-1] or 'unfinished'}, swarmcomm "
                    f"{', '.join(sorted(set(runs['version'])))}, code "
                    f"{', '.join(codes)} (provenance/runs.csv).")
    else:
        computed = "Computed by: no recorded run."
    return [campaign, computed, analysed]
