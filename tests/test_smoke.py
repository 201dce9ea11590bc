"""The published answer to exercise 4, through the public API."""

import numpy as np

import lesson

POINTS = [
    (1.4923, 0.4923, 0.4615),
    (2.5123, 1.2545, 0.3194),
    (3.1136, 1.4635, 1.7377),
    (4.9030, 2.4066, 1.7942),
]
DIRECTIONS = [
    (0.7961, 0.5949, -0.1109),
    (0.3868, 0.1344, 0.9123),
    (0.8843, 0.4661, 0.0279),
    (0.5698, 0.1123, 0.8140),
]


def test_exercise4_published_table():
    scene = lesson.Scene(
        [
            lesson.Triangle((1, 0, 0), (5, 2, 3), (3, 5, 3)),
            lesson.Triangle((2, 1, 0), (7, 1, 2), (5, 5, 3)),
        ]
    )
    path = scene.trace((1, 0, -2), (1, 1, 5))
    assert path.hits.tolist() == [0, 1, 0, 1]
    assert np.all(np.isfinite(path.points)) and np.all(np.isfinite(path.directions))
    np.testing.assert_array_equal(path.points.round(4), POINTS)
    np.testing.assert_array_equal(path.directions.round(4), DIRECTIONS)
