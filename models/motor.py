"""Electric motor + controller: torque envelope and losses (guide, Step 1 Part C, "Electric Motor
Selection" and "Accumulator Energy Determination").

Envelope at motor speed omega [rad/s] and DC-link voltage V_dc [V]:
    T <= Kt * I_max                         controller phase-current limit (RMS)
    T <= P_peak / omega                     peak power, where given
    no flux weakening:   I <= (V_dc - ke omega) / R_bemf    (back-EMF limit; hard stop at
                         omega = V_dc / ke when R_bemf = 0). R_bemf is the back-EMF line's
                         resistance (Motor.r_back_emf_ohm: back_emf_resistance_ohm, else the
                         phase resistance), not necessarily the loss resistance below
    flux weakening:      T <= Kt I_max * omega_base / omega above omega_base = V_dc / ke
    T = 0 at and above max speed.
Losses (guide):  P_loss = I_phase^2 R_phase + V_backEMF I_0,  V_backEMF = ke omega.
"""

from models.jit import jit_inline


@jit_inline
def torque_limit_nm(kt, i_max_a, p_max_w, ke, r_bemf_ohm, w_max_radps, flux_weakening,
                    w_radps, v_dc_v):
    """Largest motoring torque [Nm] available at speed w_radps >= 0 with DC voltage v_dc_v;
    ``r_bemf_ohm`` is the back-EMF line's resistance (``Motor.r_back_emf_ohm``)."""
    w = abs(w_radps)
    if w >= w_max_radps:
        return 0.0
    t = kt * i_max_a
    if w > 0.0 and p_max_w > 0.0:
        tp = p_max_w / w
        if tp < t:
            t = tp
    w_base = v_dc_v / ke
    if flux_weakening:
        if w > w_base:
            t = min(t, kt * i_max_a * w_base / w)
    elif r_bemf_ohm > 0.0:
        i_volt = (v_dc_v - ke * w) / r_bemf_ohm
        if i_volt < 0.0:
            i_volt = 0.0
        t = min(t, kt * i_volt)
    elif w >= w_base:
        t = 0.0
    return t


@jit_inline
def motor_loss_w(torque_nm, w_radps, kt, ke, r_phase_ohm, i0_a):
    """Motor loss [W]: I^2 R (I = |T| / Kt) + ke |omega| I_0."""
    i = abs(torque_nm) / kt
    return i * i * r_phase_ohm + ke * abs(w_radps) * i0_a


@jit_inline
def dc_power_w(torque_nm, w_radps, kt, ke, r_phase_ohm, i0_a, eta_inverter):
    """Power drawn from the DC link [W] (negative when regenerating)."""
    p_in = torque_nm * w_radps + motor_loss_w(torque_nm, w_radps, kt, ke, r_phase_ohm, i0_a)
    if p_in >= 0.0:
        return p_in / eta_inverter
    return p_in * eta_inverter
