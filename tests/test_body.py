"""Body models: eqs 3.2–3.6, presets, scaling and refused models."""

import numpy as np
import pytest

from workbench.body import BodyModel, Link, preset, seated_x_3dof, seated_z_4dof
from workbench.errors import InputError


def test_matrices_follow_eqs_3_2_to_3_6_for_the_preset():
    b = seated_x_3dof()
    M, D, C = b.matrices(cs=15e3, ds=1e3)
    np.testing.assert_array_equal(M, np.diag([30.0, 40.0, 15.0]))
    # eq. (5.6): d11 = d12 + ds, d22 = d2 + d12 + d23, d33 = d23 (docs/science.md §1 numbers)
    np.testing.assert_allclose(
        D, [[500 + 1000, -500, 0], [-500, 150 + 500 + 200, -200], [0, -200, 200]]
    )
    np.testing.assert_allclose(
        C, [[25e3 + 15e3, -25e3, 0], [-25e3, 2e3 + 25e3 + 8e3, -8e3], [0, -8e3, 8e3]]
    )
    assert b.parameters() == {
        "m1": 30.0,
        "m2": 40.0,
        "m3": 15.0,
        "c12": 25e3,
        "d12": 500.0,
        "c23": 8e3,
        "d23": 200.0,
        "c2": 2e3,
        "d2": 150.0,
    }


def test_generic_n_dof_matrices_are_symmetric_with_row_sums_equal_to_anchor_terms():
    # Any topology: a row of C sums to that mass's tie to ground (anchor or suspension).
    b = BodyModel(
        masses=(10.0, 5.0, 4.0, 3.0),
        links=(
            Link(1, 2, 1e3, 10),
            Link(1, 3, 2e3, 20),
            Link(3, 4, 3e3, 30),
            Link(4, None, 500, 5),
        ),
    )
    M, D, C = b.matrices(cs=7e3, ds=70)
    for X in (D, C):
        np.testing.assert_allclose(X, X.T)
    np.testing.assert_allclose(C.sum(axis=1), [7e3, 0, 0, 500])
    np.testing.assert_allclose(D.sum(axis=1), [70, 0, 0, 5])


def test_scaling_keeps_natural_frequencies_and_seat_frame():
    b90 = seated_x_3dof()
    b55 = seated_x_3dof(55.0)
    assert b55.masses[0] == 30.0
    assert b55.masses[1] == pytest.approx(40.0 * 55 / 90)
    assert b55.parameters()["c12"] == pytest.approx(25e3 * 55 / 90)

    # Without the suspension (and m1 fixed), the body's own modes are unchanged: compare
    # the occupant sub-system (m2, m3 with c2, c12 to a clamped seat, c23).
    def occupant_modes(b):
        M, _, C = b.matrices(0.0, 0.0)
        w2 = np.linalg.eigvals(np.linalg.solve(M[1:, 1:], C[1:, 1:])).real
        return np.sort(np.sqrt(w2))

    np.testing.assert_allclose(occupant_modes(b55), occupant_modes(b90), rtol=1e-12)


def test_vertical_preset_is_z_axis_and_named():
    b = seated_z_4dof()
    assert b.axis == "z" and b.n == 5
    assert "Boileau" in b.note
    assert preset("seated_z_4dof").masses == b.masses


@pytest.mark.parametrize(
    ("masses", "links", "message"),
    [
        ((30.0, 0.0), (Link(1, 2, 1e3, 10),), "m2"),
        ((30.0, -1.0), (Link(1, 2, 1e3, 10),), "m2"),
        ((30.0, 40.0), (Link(1, 2, -1e3, 10),), "c12"),
        ((30.0, 40.0), (Link(1, 2, 1e3, -10),), "d12"),
        ((30.0, 40.0, 10.0), (Link(1, 2, 1e3, 10),), "m3"),
        ((30.0, 40.0), (Link(1, 3, 1e3, 10),), "mass 3"),
        ((30.0, 40.0), (Link(2, 2, 1e3, 10),), "itself"),
        ((30.0, 40.0), (Link(1, 2, 0.0, 10),), "stiffness"),
        ((30.0, 40.0), (Link(1, 2, 1e3, 10), Link(2, 1, 1e3, 10)), "twice"),
    ],
)
def test_invalid_models_are_refused_naming_the_part(masses, links, message):
    with pytest.raises(InputError, match=message):
        BodyModel(masses=masses, links=links)


def test_unknown_preset_is_refused():
    with pytest.raises(InputError, match="seated_x_3dof"):
        preset("nobody")
