"""Test helper: the kernel's arrays and model tuple of a compiled scenario, and the compiled right-hand
side evaluated at a chosen state with every canopy open.

The state is built from NED quantities with scipy's rotations, so the tests' truth does not reuse
the kernel's attitude code.
"""

import numpy as np
from scipy.spatial.transform import Rotation

from airdrop.core import layout as L
from airdrop.core.atmosphere import ATM_US76, humidity_fill, us76_fill
from airdrop.core.dynamics import rhs


def body_to_ned(yaw_deg, pitch_deg, roll_deg):
    """Rotation matrix body -> NED of 3-2-1 Euler angles (scipy)."""
    return Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True).as_matrix()


def state(alt_m, v_ned, rates_rad_s, yaw_deg, pitch_deg, roll_deg=0.0):
    """13-value state from the altitude, the NED velocity of C, the body rates and the attitude."""
    rot = Rotation.from_euler("ZYX", [yaw_deg, pitch_deg, roll_deg], degrees=True)
    y = np.zeros(L.N_STATE)
    y[L.Y_DOWN] = -alt_m
    y[L.Y_U:L.Y_W + 1] = rot.as_matrix().T @ np.asarray(v_ned, float)
    y[L.Y_P:L.Y_R + 1] = rates_rad_s
    x, yq, z, w = rot.as_quat()  # scipy: scalar last
    y[L.Y_Q0:L.Y_Q3 + 1] = [w, x, yq, z]
    return y


def kernel_arrays(comp, p=None, canopies_open=True):
    """(par, chutes, cs, rt, atm) as the flight loop prepares them: every canopy open and fully inflated
    (``canopies_open``), or none deployed (the state at release)."""
    par = comp.p if p is None else p
    nc = comp.n_chutes
    c0 = L.chute_base(0)
    chutes = par[c0:c0 + nc * L.N_CHUTE].copy().reshape((nc, L.N_CHUTE))
    cs = np.zeros((nc, L.N_CS))
    cs[:, L.CS_TSEP] = np.nan
    if canopies_open:
        cs[:, L.CS_DEPLOYED] = 1.0
        cs[:, L.CS_FROM] = cs[:, L.CS_TO] = 1.0
        cs[:, L.CS_T0] = -100.0
    rt = np.array([par[L.G_MASS], par[L.G_IXX], par[L.G_IYY], par[L.G_IZZ], 0.0])
    atm = comp.atm.copy()
    if atm[0] == ATM_US76:
        us76_fill(atm, par[L.G_TEMP_OFFSET])
    humidity_fill(atm, par[L.G_HUMIDITY_RH], par[L.G_HUMIDITY_SCALE])
    return par, chutes, cs, rt, atm


def flight_model(comp, p=None, canopies_open=True):
    """The kernel's model tuple (``layout.FlightModel``) of :func:`kernel_arrays`."""
    par, chutes, cs, rt, atm = kernel_arrays(comp, p, canopies_open)
    return L.FlightModel(par, chutes, cs, rt, atm, comp.wmodel, comp.wtab, comp.gtab, comp.mach_axis, comp.alpha_axis,
                         comp.aero_coef)


def evaluate(comp, y, t=0.0, p=None, gtab=None, rt=None, chutes=None):
    """(dy, aux) of the compiled rhs at state ``y`` and time ``t``."""
    par, ch, cs, rt0, atm = kernel_arrays(comp, p)
    dy = np.zeros(L.N_STATE)
    aux = np.zeros(L.N_AUX)
    rhs(t, y, dy, aux, par, ch if chutes is None else chutes, cs, rt0 if rt is None else rt, atm, comp.wmodel,
        comp.wtab, comp.gtab if gtab is None else gtab, comp.mach_axis, comp.alpha_axis, comp.aero_coef)
    return dy, aux
