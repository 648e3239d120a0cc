"""The build stamp (fmus.build_stamp) tells a dist/ built from the current sources from a stale one."""

from __future__ import annotations

from pathlib import Path

from fmus.build_stamp import STAMP_NAME, source_hash, stamp_is_current, write_stamp


def _repository(root: Path) -> Path:
    (root / "fmus" / "tire" / "native").mkdir(parents=True)
    (root / "fmus" / "tire" / "equations.py").write_text("STIFFNESS = 1.0\n")
    (root / "fmus" / "tire" / "native" / "tire.c").write_text("double k = 1.0;\n")
    (root / "ssp").mkdir()
    (root / "ssp" / "SystemStructure.ssd").write_text("<ssd/>\n")
    (root / "nibble").mkdir()
    (root / "nibble" / "dist.py").write_text("# pack dist/\n")
    return root


def test_a_fresh_build_is_current_and_any_source_edit_makes_it_stale(tmp_path):
    repo, dist = _repository(tmp_path / "repo"), tmp_path / "dist"
    dist.mkdir()
    assert not stamp_is_current(repo, dist)  # never built
    assert write_stamp(repo, dist) == dist / STAMP_NAME
    assert stamp_is_current(repo, dist)
    for edited in (
        "fmus/tire/equations.py",
        "fmus/tire/native/tire.c",
        "ssp/SystemStructure.ssd",
        "nibble/dist.py",
    ):
        original = (repo / edited).read_text()
        (repo / edited).write_text(original + "# edited\n")
        assert not stamp_is_current(repo, dist), edited
        (repo / edited).write_text(original)
        assert stamp_is_current(repo, dist), edited  # the hash is of content, not of times


def test_a_new_or_renamed_source_changes_the_hash_and_compiled_files_do_not(tmp_path):
    repo = _repository(tmp_path / "repo")
    before = source_hash(repo)
    (repo / "fmus" / "tire" / "__pycache__").mkdir()
    (repo / "fmus" / "tire" / "__pycache__" / "equations.cpython-311.pyc").write_bytes(b"\0compiled")
    (repo / "fmus" / "tire" / "native" / "tire.o").write_bytes(b"\0object")
    assert source_hash(repo) == before
    (repo / "fmus" / "tire" / "lateral.py").write_text("")
    assert source_hash(repo) != before
    (repo / "fmus" / "tire" / "lateral.py").rename(repo / "fmus" / "tire" / "contact.py")
    renamed = source_hash(repo)
    assert renamed != before
    (repo / "fmus" / "tire" / "contact.py").unlink()
    assert source_hash(repo) == before


def test_the_stamp_is_replaced_whole_and_leaves_no_partial_file(tmp_path):
    repo, dist = _repository(tmp_path / "repo"), tmp_path / "dist"
    dist.mkdir()
    (dist / STAMP_NAME).write_text("an older build\n")
    write_stamp(repo, dist)
    assert (dist / STAMP_NAME).read_text() == source_hash(repo) + "\n"
    assert sorted(p.name for p in dist.iterdir()) == [STAMP_NAME]
