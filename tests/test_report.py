"""The reproduction report and the README's index: built from the files, matching the files."""

import re

from flexarm import paths, report, workbook

README = (paths.ROOT / "README.md").read_text()
INDEX = re.findall(r"^\| ([^|]+?) \| [^|]+ \| `(\d\d_\w+)` \| `([\w.]+)` \|$", README, re.MULTILINE)


def test_every_row_has_a_verdict_from_the_committed_results():
    df = report.build_report()
    assert list(df["item"][:2]) == ["Fig. 1", "Eqs. (1)-(2)"]
    assert set(df["status"]) <= set(report.STATUSES), df[~df["status"].isin(report.STATUSES)]
    for n in range(1, 23):
        assert f"Fig. {n}" in set(df["item"])
    assert {"Table 1", "Eq. (16)", "best ARX order", "6 % overshoot", "0.002 steady-state error"} <= set(
        df["item"]
    )


def test_missing_results_say_not_run_instead_of_failing(tmp_path):
    df = report.build_report(tmp_path)
    assert (df.loc[df["item"] == "Eq. (16)", "status"] == "not run").all()
    assert (df.loc[df["item"] == "Fig. 2", "status"] == "reproduced").all()  # needs no numbers


def test_readme_index_matches_the_report_and_the_files():
    notebooks = {nb.path.stem for nb in workbook.discover()}
    listed = {file for _, _, file in INDEX}
    for item, _nb, file in report.figure_index():
        assert (item, file) in {(i.strip(), f) for i, _, f in INDEX}, f"{item} {file} not in README"
    for _, nb, file in INDEX:
        assert nb in notebooks, nb
        assert (paths.FIGURES / file).exists(), f"README names {file}, which is not in figures/"
    on_disk = {
        p.name
        for p in paths.FIGURES.iterdir()
        if re.match(r"(fig\d\d\w*\.png|tab\w+\.csv|explorer\.png)$", p.name)
    }
    assert on_disk == listed, (
        f"in figures/ but not in README: {on_disk - listed}; in README only: {listed - on_disk}"
    )


def test_the_notebooks_write_every_file_the_index_names():
    written = {name for nb in workbook.discover() for name in workbook.figures_written(nb.path)}
    for _, _nb, file in INDEX:
        stem = file.rsplit(".", 1)[0]
        assert stem in written or file == "explorer.png", f"no notebook writes {file}"
