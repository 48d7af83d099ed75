"""Pages, assets and the REST API of the lab server."""

from __future__ import annotations

import csv
import gzip
import io
import json
from pathlib import Path

import numpy as np
import orjson
import pytest

from adaptlab.server.lesson import load_lesson
from adaptlab.server.simulations import build_simulations
from adaptlab.sim.simulate import run
from tests.server.support import FIXTURE_LESSON, LESSON_ID

REPO = Path(__file__).resolve().parents[2]


def test_catalogue_lists_every_lesson_with_its_title(make_client) -> None:
    client = make_client()
    response = client.get("/api/lessons")
    assert response.status_code == 200
    lessons = response.json()
    assert [entry["id"] for entry in lessons] == [LESSON_ID]
    entry = lessons[0]
    assert entry["title"] == "Server test: two NN arms and a PD arm"
    assert entry["paper"] == "000"
    assert entry["broken"] is False
    assert set(entry) >= {"id", "title", "summary", "paper"}


def test_bundled_lessons_are_listed_by_file_stem() -> None:
    from fastapi.testclient import TestClient

    from adaptlab.server.app import create_app
    from adaptlab.server.settings import Settings

    stems = sorted(p.stem for p in (REPO / "lessons").glob("*.yaml"))
    with TestClient(create_app(Settings())) as client:
        ids = [entry["id"] for entry in client.get("/api/lessons").json()]
    assert ids == stems


def test_pages_are_the_static_html(make_client) -> None:
    client = make_client()
    index = client.get("/")
    assert index.status_code == 200
    assert index.text == (REPO / "static" / "index.html").read_text(encoding="utf-8")
    page = client.get(f"/lessons/{LESSON_ID}")
    assert page.status_code == 200
    assert page.text == (REPO / "static" / "lesson.html").read_text(encoding="utf-8")
    assert client.get("/lessons/no_such_lesson").status_code == 404
    assert client.get("/static/../server/app.py").status_code == 404


def test_lesson_json_is_the_validated_yaml(make_client) -> None:
    client = make_client()
    response = client.get(f"/api/lessons/{LESSON_ID}")
    assert response.status_code == 200
    data = response.json()
    expected = load_lesson(FIXTURE_LESSON).model_dump(mode="json")
    for step in expected["steps"]:
        step.pop("expect")  # the claims stay on the server, as the tasks' checks do
    assert data["id"] == LESSON_ID
    assert data["runs"] == ["augmented_nn", "standard_nn", "pd"]
    for key in ("title", "summary", "steps", "controls", "plots", "compare"):
        assert data[key] == expected[key], key
    assert client.get("/api/lessons/nope").status_code == 404


def test_schema_endpoint_serves_the_lesson_schema_file(make_client, lessons_dir: Path) -> None:
    schema = REPO / "lessons" / "lesson.schema.json"
    if not schema.is_file():
        pytest.skip("lessons/lesson.schema.json not generated yet")
    client = make_client(schema_file=schema)
    response = client.get("/api/schema")
    assert response.status_code == 200
    assert response.json() == json.loads(schema.read_text(encoding="utf-8"))
    assert "properties" in response.json()
    # Without a schema file the endpoint says how to make one instead of inventing one.
    missing = make_client(schema_file=lessons_dir / "absent.json").get("/api/schema")
    assert missing.status_code == 404
    assert "adaptlab schema" in missing.json()["detail"]


def test_schema_is_strict_json_a_browser_can_parse(make_client) -> None:
    schema = REPO / "lessons" / "lesson.schema.json"
    if not schema.is_file():
        pytest.skip("lessons/lesson.schema.json not generated yet")
    body = make_client(schema_file=schema).get("/api/schema").content
    try:
        orjson.loads(body)  # like JSON.parse: no NaN or Infinity
    except orjson.JSONDecodeError as exc:
        pytest.fail(
            f"lessons/lesson.schema.json is not strict JSON ({exc}); a non-finite default "
            "(e.g. t_off = inf) must be written without Infinity"
        )


def test_meshcat_bundle_comes_from_the_installed_package(make_client) -> None:
    import meshcat

    bundle = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    client = make_client()
    plain = client.get("/vendor/meshcat/main.min.js", headers={"Accept-Encoding": "identity"})
    assert plain.status_code == 200
    assert plain.content == bundle.read_bytes()
    assert plain.headers["content-type"].startswith("text/javascript")
    assert not (REPO / "static" / "vendor").exists(), "the bundle must not be copied into the repo"


def test_assets_are_gzipped_once_and_revalidated(make_client) -> None:
    client = make_client()
    first = client.get("/vendor/meshcat/main.min.js", headers={"Accept-Encoding": "gzip"})
    assert first.headers["content-encoding"] == "gzip"
    # httpx decodes the body; the wire size is what a classroom network carries.
    assert int(first.headers["content-length"]) < len(first.content) / 2
    etag = first.headers["etag"]
    again = client.get("/vendor/meshcat/main.min.js", headers={"If-None-Match": etag})
    assert again.status_code == 304


@pytest.mark.parametrize(
    ("url", "library_file"),
    [
        ("/vendor/uplot/uPlot.esm.js", "uplot/dist/uPlot.esm.js"),
        ("/vendor/katex/katex.mjs", "katex/dist/katex.mjs"),
        ("/vendor/marked/marked.esm.js", "marked/lib/marked.esm.js"),
    ],
)
def test_browser_libraries_come_from_node_modules(make_client, url: str, library_file: str) -> None:
    path = REPO / "node_modules" / library_file
    if not path.is_file():
        pytest.skip("node_modules not installed (npm ci)")
    response = make_client().get(url)
    assert response.status_code == 200
    assert response.content == path.read_bytes()
    assert make_client().get("/vendor/uplot/../package.json").status_code == 404


def _reference_run(controller: str, duration: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    lesson = load_lesson(FIXTURE_LESSON)
    sim = build_simulations(lesson.experiment, [controller])[controller]
    result = run(sim, duration)
    return result.t, result.signals


def test_headless_run_json_has_every_signal_of_the_simulation(make_client) -> None:
    client = make_client()
    response = client.get(
        f"/api/lessons/{LESSON_ID}/run",
        params={"controller": "standard_nn", "duration": 0.5, "format": "json", "hz": 1000},
    )
    assert response.status_code == 200
    assert "attachment" in response.headers["content-disposition"]
    data = orjson.loads(response.content)  # orjson rejects NaN: the download is finite
    t, signals = _reference_run("standard_nn", 0.5)
    assert data["controller"] == "standard_nn"
    np.testing.assert_array_equal(data["t"], t)
    assert set(data["signals"]) == set(signals) - {"t"}
    np.testing.assert_array_equal(data["signals"]["e"]["values"], signals["e"])
    assert data["signals"]["e"]["unit"] == "rad"
    assert data["diverged"] is None


def test_headless_run_csv_is_decimated_to_the_asked_rate(make_client) -> None:
    client = make_client()
    response = client.get(
        f"/api/lessons/{LESSON_ID}/run",
        params={"controller": "pd", "duration": 1.0, "format": "csv", "hz": 100},
    )
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(response.text)))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    # The one CSV layout of server/headless.py: t, then <run>.<signal>[i] [unit].
    assert header[0] == "t [s]"
    assert "pd.e[0] [rad]" in header and "pd.tau[1] [N m]" in header
    assert "pd.t [s]" not in header and "pd.norm_W1" in header
    # 1 s at 1 ms steps is 1000 rows; every 10th is kept at 100 Hz.
    assert body.shape[0] == 100
    np.testing.assert_allclose(np.diff(body[:, 0]), 0.01, atol=1e-12)
    t, signals = _reference_run("pd", 1.0)
    np.testing.assert_array_equal(body[:, header.index("pd.e[1] [rad]")], signals["e"][::10, 1])


def test_headless_run_refuses_bad_parameters(make_client) -> None:
    client = make_client(max_run_duration_s=5.0)
    url = f"/api/lessons/{LESSON_ID}/run"
    assert client.get(url, params={"controller": "nope"}).status_code == 422
    assert client.get(url, params={"duration": 6}).status_code == 422
    assert client.get(url, params={"duration": "nan"}).status_code == 422
    assert client.get(url, params={"format": "xml"}).status_code == 422
    assert client.get("/api/lessons/nope/run").status_code == 404


def test_api_responses_are_gzipped(make_client) -> None:
    response = make_client().get(f"/api/lessons/{LESSON_ID}", headers={"Accept-Encoding": "gzip"})
    assert response.headers.get("content-encoding") == "gzip"


def test_a_broken_lesson_is_listed_and_the_others_still_serve(
    make_client, lessons_dir: Path
) -> None:
    (lessons_dir / "broken.yaml").write_text("title: [unclosed\n", encoding="utf-8")
    (lessons_dir / "wrong_key.yaml").write_text(
        FIXTURE_LESSON.read_text(encoding="utf-8") + "colour: blue\n", encoding="utf-8"
    )
    client = make_client()
    lessons = {entry["id"]: entry for entry in client.get("/api/lessons").json()}
    assert set(lessons) == {"broken", "wrong_key", LESSON_ID}
    assert lessons[LESSON_ID]["broken"] is False
    assert lessons["broken"]["broken"] is True
    assert "YAML syntax" in lessons["broken"]["error"]
    assert (
        "colour" in lessons["wrong_key"]["error"] and "unknown key" in lessons["wrong_key"]["error"]
    )
    detail = client.get("/api/lessons/wrong_key").json()["detail"]
    assert detail["broken"] is True
    assert detail["issues"][0]["path"] == "colour"
    # The page of a broken lesson still loads (it shows the loader's message).
    assert client.get("/lessons/broken").status_code == 200
    assert client.get(f"/api/lessons/{LESSON_ID}").status_code == 200


def test_an_edited_lesson_is_reloaded(make_client, lessons_dir: Path) -> None:
    import os

    client = make_client()
    path = lessons_dir / FIXTURE_LESSON.name
    text = path.read_text(encoding="utf-8").replace("Server test:", "Edited:")
    path.write_text(text, encoding="utf-8")
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000_000))
    assert client.get("/api/lessons").json()[0]["title"].startswith("Edited:")


def test_gzip_body_decodes_to_the_file(make_client) -> None:
    # Read the raw (undecoded) body to check what actually went over the wire.
    client = make_client()
    with client.stream(
        "GET", "/static/lesson.html", headers={"Accept-Encoding": "gzip"}
    ) as response:
        raw = b"".join(response.iter_raw())
    assert response.headers["content-encoding"] == "gzip"
    assert gzip.decompress(raw) == (REPO / "static" / "lesson.html").read_bytes()
