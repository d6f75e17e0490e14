"""tools/data_paths.py: the BROAD folder from $SEPAHRS_BROAD, else ../shared/data/broad beside the repository
where it exists, else none."""
from sepahrs.tools import data_paths


def test_the_environment_variable_comes_first(tmp_path, monkeypatch):
    monkeypatch.setenv("SEPAHRS_BROAD", str(tmp_path / "broad"))
    assert data_paths.broad_folder() == tmp_path / "broad"


def test_the_folder_beside_the_repository_where_it_exists(tmp_path, monkeypatch):
    monkeypatch.delenv("SEPAHRS_BROAD", raising=False)
    monkeypatch.setattr(data_paths, "BESIDE_REPOSITORY", tmp_path)
    assert data_paths.broad_folder() == tmp_path


def test_none_without_either(tmp_path, monkeypatch):
    monkeypatch.setenv("SEPAHRS_BROAD", "")
    monkeypatch.setattr(data_paths, "BESIDE_REPOSITORY", tmp_path / "absent")
    assert data_paths.broad_folder() is None
    assert "SEPAHRS_BROAD" in data_paths.WHERE and "github.com/dlaidig/broad" in data_paths.WHERE
