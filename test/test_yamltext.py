"""yamltext: aliases refused before expansion, errors without the file's text."""

import pytest
import yaml

from loadopt_ros import yamltext


def test_plain_yaml_and_json_and_anchors_without_aliases():
    assert yamltext.load("a: &x 1\nb: [1, 2]\n") == {"a": 1, "b": [1, 2]}
    assert yamltext.load('{"a": [1, 2.5, "t"]}') == {"a": [1, 2.5, "t"]}
    assert yamltext.load(b"k: v\n") == {"k": "v"}


def test_an_alias_is_refused_at_once_with_its_place():
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    with pytest.raises(yamltext.AliasRefused) as exc:
        yamltext.load(bomb)
    assert (exc.value.line, exc.value.column) == (2, 8)
    assert yamltext.describe_error(exc.value).startswith("a YAML alias (*name) at line 2")
    with pytest.raises(yamltext.AliasRefused):
        yamltext.load("base: &b {x: 1}\nother:\n  <<: *b\n")  # merge keys use aliases too


def test_error_text_names_the_place_not_the_content():
    secret = "root:$6$secret_hash:1:\n  password: [\n"
    with pytest.raises(yaml.YAMLError) as exc:
        yamltext.load(secret)
    text = yamltext.describe_error(exc.value)
    assert "secret_hash" not in text and "password" not in text
    assert "line 3, column 1" in text and len(text) < 200
