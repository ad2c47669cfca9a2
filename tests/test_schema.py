"""How a config key is declared (sfcore.runs.schema): one dataclass field, read back as a Key."""

from dataclasses import dataclass

from sfcore.runs.schema import (
    REQUIRED,
    distinct_names_from,
    key,
    must_be_positive,
    one_of,
    schema_of,
    trial_count,
    valid_axes,
)


def test_a_field_declared_with_key_reads_back_as_its_key():
    @dataclass(frozen=True, kw_only=True)
    class Section:
        speed: float = key("float", 1.5, must_be_positive, "speed [m/s]")
        names: tuple[str, ...] = key("strings", ["a"], distinct_names_from("a", "b"), "which")
        kind: str = key("str", REQUIRED, one_of("x", "y"), "the kind")

    keys = schema_of(Section)
    assert keys["speed"].kind == "float" and keys["speed"].default == 1.5 and not keys["speed"].required
    assert keys["speed"].doc == "speed [m/s]" and keys["names"].default == ["a"]  # as TOML writes it
    assert keys["kind"].required and keys["kind"].default is None
    assert Section(kind="x").names == ("a",)


def test_the_checks_say_what_is_wrong_or_nothing():
    assert must_be_positive(1.0) is None and must_be_positive(0.0) == "must be > 0"
    assert one_of("x")("x") is None and "one of ['x']" in one_of("x")("z")
    assert distinct_names_from("a", "b")(("a", "a")) is not None and distinct_names_from("a", "b")(("b",)) is None
    assert valid_axes("xy") is None and "subset of 'xyz'" in valid_axes("xq")
    assert trial_count(1) is None and trial_count(0) is not None
