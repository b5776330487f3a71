"""The foundation law on scripted settlement histories (no solver involved)."""
import numpy as np
import pytest

from transrad_ros.core.model import law

K = {'A': np.array([10.0]), 'B': np.array([19.0]), 'C': np.array([28.0]),
     'D': np.array([10.0])}
U_EL = 1.0


def drive(history):
    """Feed u(t) sample by sample; return the branch names visited and the reactions."""
    f = law.Foundation(k=K, c=np.array([1.0]), c_S=0.1, u_el=U_EL)
    visited, reactions = ['A'], []
    for u_prev, u in zip(history[:-1], history[1:]):
        uu, ud = np.array([u]), np.array([u - u_prev])
        for _, _, to in f.switch_branches(uu, ud):
            visited.append(law.NAMES[to])
        reactions.append(float(f.reaction(uu)[0]))
    return f, visited, np.array(reactions)


def test_loading_unloading_separation_recontact_reloading():
    up = np.linspace(0, 2.0, 201)
    down = np.linspace(2.0, -0.5, 251)[1:]
    up2 = np.linspace(-0.5, 3.0, 351)[1:]
    f, visited, R = drive(np.concatenate([up, down, up2]))
    assert visited == ['A', 'B', 'C', 'D', 'S', 'D', 'C', 'B']
    assert R[-1] == pytest.approx(10 * 1.0 + 19 * (3.0 - 1.0))   # back on the virgin curve B
    assert np.all(R >= -1e-12)                                # never pulls the beam down


def test_plastic_settlement_by_hand():
    """Peak at u_m = 2: R_m = k_A u_el + k_B (u_m - u_el) = 29, R_CD = k_A u_el = 10,
    u_CD = u_m - (R_m - R_CD)/k_C, u_pl = u_CD - R_CD/k_D = 0.321 (u_m - u_el) (physics.md).
    """
    f = law.Foundation(k=K, c=np.array([1.0]), c_S=0.1, u_el=U_EL)
    f.switch_branches(np.array([1.5]), np.array([1.0]))                     # A -> B
    f.switch_branches(np.array([1.99]), np.array([-1.0]), np.array([2.0]))  # located peak
    assert f.R_m[0] == pytest.approx(29.0)
    assert f.u_pl[0] == pytest.approx(2.0 - 19.0 / 28.0 - 1.0)
    assert f.u_pl[0] / (2.0 - U_EL) == pytest.approx(0.321, abs=1e-3)


def test_reaction_is_continuous_along_the_path():
    u = np.concatenate([np.linspace(0, 2.0, 2001), np.linspace(2.0, -0.5, 2501)[1:],
                        np.linspace(-0.5, 3.0, 3501)[1:]])
    _, _, R = drive(u)
    assert np.abs(np.diff(R)).max() < 0.05                    # steps of 1e-3 in u, k <= 28


def test_cycle_on_C_below_the_peak_adds_no_plastic_settlement():
    u = np.concatenate([np.linspace(0, 2.0, 201), np.linspace(2.0, 1.5, 51)[1:],
                        np.linspace(1.5, 1.95, 46)[1:], np.linspace(1.95, 1.5, 46)[1:]])
    f, visited, _ = drive(u)
    u_pl = f.u_pl[0]
    assert visited == ['A', 'B', 'C']
    assert u_pl == pytest.approx(2.0 - 19.0 / 28.0 - 1.0, rel=2e-2)   # peak sampled at 1.99


def test_virgin_node_never_separates():
    u = np.concatenate([np.linspace(0, 0.9, 10), np.linspace(0.9, -0.5, 15)[1:]])
    f, visited, R = drive(u)
    assert visited == ['A'] and f.u_pl[0] == 0.0
    assert R[-1] == pytest.approx(10 * -0.5)                  # linear both ways


def test_switch_ratio_moves_the_C_D_switch():
    """R_CD = 0.5 k_A u_el: u_CD = u_m - (R_m - 5)/k_C, u_pl = u_CD - 5/k_D."""
    f = law.Foundation(k=K, c=np.array([1.0]), c_S=0.1, u_el=U_EL, switch_ratio=0.5)
    f.switch_branches(np.array([1.5]), np.array([1.0]))
    f.switch_branches(np.array([1.99]), np.array([-1.0]), np.array([2.0]))
    assert f.u_pl[0] == pytest.approx(2.0 - 24.0 / 28.0 - 0.5)
