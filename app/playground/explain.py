"""The page's plain-words explanations of what the views show."""

WHAT_AM_I_SEEING = """\
**The idea.** Each attractor asks for a generalized force `f` (how it would like the whole
body, floating base included, to be pushed). The robot has motors only at its joints and must
keep its feet on the floor, so each request is projected: the joints get `P f` (Eq. 3). The
torque sent to the motors is the sum `tau = tau_GC + sum_k w_k P f_k` (Eq. 1): gravity
compensation plus every attractor times its weight.

**Weights.** One row per attractor: switch it on or off, move its weight (log scale, the
label shows the weight), and the bar shows its share of the attractors' torque right now.
*Presets* load a scene that changes one thing, to compare.

**Torque on the body.** A ring at each joint, in the plane the joint turns in: the longer the
arc, the larger the torque (a full turn is 20 N m), the arrow shows which way it turns. Choose
the total, gravity compensation alone or one attractor; *dominant* colours each joint by the
attractor with the largest weighted torque there (legend below the selector).

**Contact forces.** A red arrow beside each sole: the floor's force on that foot (from
MuJoCo, 1.5 mm per N), joined by a line on the floor to the foot's centre of pressure, where
it acts.

**Plots.** The chosen joint's torque: every attractor's share, gravity compensation and the
total (the paper's Fig. 5a for any joint); effort and momenta below. *Projection of* puts an
attractor's request `w S f` (light bars) beside the torque it becomes `w P f` (dark bars): the
difference, and the base part no motor can apply, is what keeping the feet planted changes.

**Speed.** Slow motion down to 0.05x real time; the control still runs every 1 ms of simulated
time. *Step 1 ms* advances one control tick.
"""
