"""The ROS bridge's ROS-free parts: the field-test language and the Image conversion.

These need neither rclpy nor any message package (messages are stood in for by plain objects
with the same attributes), so they run everywhere.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from pnpy.ros.expr import ExprError, parse_test, parse_topic_test
from pnpy.ros.image import image_to_bgr


@pytest.mark.parametrize(
    ("text", "path", "op", "literal"),
    [
        ("percentage < 0.2", ("percentage",), "<", 0.2),
        ("pose.position.x>=-3", ("pose", "position", "x"), ">=", -3),
        ("cells[2] != 1e3", ("cells", 2), "!=", 1000.0),
        ("sequence.5>3", ("sequence", 5), ">", 3),
        ("mode == 'tour'", ("mode",), "==", "tour"),
        ('mode == "a b"', ("mode",), "==", "a b"),
        ("present == true", ("present",), "==", True),
        ("present", ("present",), None, None),
    ],
)
def test_field_tests_parse(text: str, path: tuple, op: str | None, literal: object) -> None:
    t = parse_test(text)
    assert (t.path, t.op, t.literal) == (path, op, literal)


@pytest.mark.parametrize(
    ("text", "column"),
    [
        ("", 1),
        ("1abc < 2", 1),
        ("a. < 2", 3),
        ("a < ", 5),
        ("a = 2", 3),
        ("a < 2 b", 7),
        ("a < true", 5),
        ("__class__ == 1", 1),
        ("a[x] == 1", 2),
    ],
)
def test_field_tests_that_do_not_parse_say_where(text: str, column: int) -> None:
    with pytest.raises(ExprError) as err:
        parse_test(text)
    assert err.value.column == column


def test_topic_tests_split_the_topic_at_the_first_dot() -> None:
    assert parse_topic_test("/battery.percentage < 0.2")[0] == "/battery"
    topic, test = parse_topic_test("/robot/door")
    assert topic == "/robot/door" and test.path == ("data",) and test.op is None
    topic, test = parse_topic_test("mode.data == 'x'")
    assert topic == "mode" and test.literal == "x"


def test_evaluation_is_unknown_rather_than_an_error() -> None:
    msg = SimpleNamespace(percentage=0.1, present=True, mode="tour", cells=[3.0, 4.0], nan=float("nan"))
    assert parse_test("percentage < 0.2").evaluate(msg) is True
    assert parse_test("percentage > 0.2").evaluate(msg) is False
    assert parse_test("present").evaluate(msg) is True
    assert parse_test("mode == 'tour'").evaluate(msg) is True
    assert parse_test("cells[1] == 4").evaluate(msg) is True
    assert parse_test("cells[5] == 4").evaluate(msg) is None  # no such element
    assert parse_test("missing < 1").evaluate(msg) is None
    assert parse_test("mode < 1").evaluate(msg) is None  # text against a number
    assert parse_test("percentage").evaluate(msg) is None  # a number is not a boolean
    assert parse_test("present == 1").evaluate(msg) is None  # no bool/number mixing
    assert parse_test("nan < 1").evaluate(msg) is None


def test_images_become_bgr_whatever_their_8_bit_encoding() -> None:
    rgb = np.array([[[10, 20, 30], [40, 50, 60]]], dtype=np.uint8)  # 1 x 2
    out = image_to_bgr(1, 2, "rgb8", 6, rgb.tobytes())
    assert out.tolist() == [[[30, 20, 10], [60, 50, 40]]]
    assert image_to_bgr(1, 2, "bgr8", 6, rgb.tobytes()).tolist() == rgb.tolist()
    mono = image_to_bgr(2, 2, "mono8", 2, bytes([1, 2, 3, 4]))
    assert mono.shape == (2, 2, 3) and mono[1, 0].tolist() == [3, 3, 3]
    rgba = image_to_bgr(1, 1, "rgba8", 4, [1, 2, 3, 255])
    assert rgba.tolist() == [[[3, 2, 1]]]


def test_padded_rows_are_cut_to_the_image_width() -> None:
    data = bytes([1, 2, 3, 99, 99, 4, 5, 6, 99, 99])  # 2 rows of one bgr8 pixel, step 5
    out = image_to_bgr(2, 1, "bgr8", 5, data)
    assert out.tolist() == [[[1, 2, 3]], [[4, 5, 6]]]
    assert out.flags["C_CONTIGUOUS"]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ((2, 2, "16UC1", 4, bytes(8)), "unsupported image encoding"),
        ((2, 2, "bgr8", 6, bytes(5)), "bytes"),
        ((2, 2, "bgr8", 3, bytes(12)), "shorter than a row"),
        ((0, 2, "bgr8", 6, b""), "empty image"),
    ],
)
def test_images_that_cannot_be_read_say_why(args: tuple, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        image_to_bgr(*args)
