"""The memory layout of the DEM time-step kernel (:mod:`.step`): the indices into its
parameter, counter and scratch arrays, its wall ids, event fields and record columns.

Every pass of the kernel (:mod:`.step_pairs`, :mod:`.step_walls`, :mod:`.step_records`)
reads them as ``L.NAME`` of this module; :mod:`.step` re-exports them all.
"""

from __future__ import annotations

import math

# ---- indices into the float parameter vector P
K_N, K_T, ZETA_N, ZETA_T, MU, CLAMP = 0, 1, 2, 3, 4, 5
RADIUS, LENGTH, OMEGA, GX, GY, GZ, DT = 6, 7, 8, 9, 10, 11, 12
LIFT_H, LIFT_W, LIFT_COS, LIFT_SIN, LIFT_OFFSET = 13, 14, 15, 16, 17
SKIN, CELL, LIFT_REACH = 18, 19, 20
COLL_WIN = 21  # longest collision of a ball of unit mass, s / sqrt(kg) (see the events)
# contact-model coefficients (c0..c3 of contact.model_force) of ball pairs and of walls,
# and the rolling-resistance coefficient
PC0, PC1, PC2, PC3, WC0, WC1, WC2, WC3, MU_ROLL = 22, 23, 24, 25, 26, 27, 28, 29, 30
# the lifter profile (geometry.PROFILES) and the radius of its rounded top edges
LIFT_PROFILE, LIFT_TOP_R = 31, 32
N_P = 33
# ---- indices into the integer parameter vector IP
DIMS, N_LIFT, N_BINS, HISTORY, N_ORD = 0, 1, 2, 3, 4
MODEL = 5  # contact model id (contact.MODELS)
N_IP = 6
# ---- indices into the counter vector C (in/out)
C_EVENTS, C_REBUILDS, C_CUR, C_ERROR, C_ERR_STEP, C_ERR_BALL, C_NBR, C_OVERFLOW = range(8)
C_CONTACTS = 8  # shell contacts in the exact-angle buffer
N_C = 9
# columns of the packed per-ball rows (pk) the pair loop reads of a partner
PK_X, PK_R, PK_V, PK_W, PK_M = 0, 3, 4, 7, 10
N_PK = 12  # 96 bytes a row
# columns of the exact-angle contact buffer cb_f: cos, sin of the mill-frame theta, the
# radial force, 1 for a sustained contact (0 in its collision)
CB_COS, CB_SIN, CB_F, CB_SUST = 0, 1, 2, 3
N_CB = 4
# error codes
ERR_NONE, ERR_NAN, ERR_ESCAPED, ERR_NEIGHBOURS = 0, 1, 2, 3
# wall ids
WALL_SHELL, WALL_END0, WALL_END1, WALL_LIFTER0 = -1, -2, -3, -10
# event record fields (hist_ev last axis) and output event fields (ev_f columns)
EV_T_START, EV_T_LAST, EV_IMPULSE, EV_PEAK, EV_T_PEAK, EV_THETA, EV_VN0 = range(7)
# the collision part of an event (first touch until the rebound ends: the normal velocity,
# after turning from approach to separation, turns back to approach) and its phase
EV_PHASE, EV_C_IMP, EV_C_TMOM, EV_C_END, EV_C_PEAK, EV_C_THETA = range(7, 13)
# lifter contacts: the lifter's index (-1 for other walls) and the collision's impulse on
# it, radial and face-normal at its foot
EV_LIFTER, EV_C_JR, EV_C_JF = range(13, 16)
N_EV = 16
#: phases of a wall contact: compression, rebound, sustained (after the collision)
PH_COMPRESS, PH_REBOUND, PH_SUSTAINED = 0.0, 1.0, 2.0
# channels of the exact-angle recording: lift_acc columns
LF_RADIAL, LF_FACE, LF_MOMENT = 0, 1, 2
TWO_PI = 2.0 * math.pi
#: rows of the wall-contact and ended-contact records per ball, and per range on top (a
#: ball touches at most the shell, three lifters and two end walls); range ``c`` of ``T``
#: writes from row ``REC_PER_BALL * lo_c + REC_PAD * c``
REC_PER_BALL, REC_PAD = 6, 16
#: columns of the pair buffer pf: force on the lower ball i, n x f_t, rolling torque on i
PF_F, PF_C, PF_M = 0, 3, 6
N_PF = 9
#: columns of wr_f: contact torque term, radial load term, then per wall kind: shell
#: (cos, sin, fn, sustained), lifter (radial, face, moment), end wall (fn)
WR_TQ, WR_FR, WR_A, WR_B, WR_C, WR_D = range(6)
N_WR = 6
#: columns of wr_i: wall id, load bin (-1: none), lifter k or end-wall bin, phase index
WI_WID, WI_BIN, WI_K, WI_PH = range(4)
N_WI = 4

__all__ = [
    "CB_COS",
    "CB_F",
    "CB_SIN",
    "CB_SUST",
    "CELL",
    "CLAMP",
    "COLL_WIN",
    "C_CONTACTS",
    "C_CUR",
    "C_ERROR",
    "C_ERR_BALL",
    "C_ERR_STEP",
    "C_EVENTS",
    "C_NBR",
    "C_OVERFLOW",
    "C_REBUILDS",
    "DIMS",
    "DT",
    "ERR_ESCAPED",
    "ERR_NAN",
    "ERR_NEIGHBOURS",
    "ERR_NONE",
    "EV_C_END",
    "EV_C_IMP",
    "EV_C_JF",
    "EV_C_JR",
    "EV_C_PEAK",
    "EV_C_THETA",
    "EV_C_TMOM",
    "EV_IMPULSE",
    "EV_LIFTER",
    "EV_PEAK",
    "EV_PHASE",
    "EV_THETA",
    "EV_T_LAST",
    "EV_T_PEAK",
    "EV_T_START",
    "EV_VN0",
    "GX",
    "GY",
    "GZ",
    "HISTORY",
    "K_N",
    "K_T",
    "LENGTH",
    "LF_FACE",
    "LF_MOMENT",
    "LF_RADIAL",
    "LIFT_COS",
    "LIFT_H",
    "LIFT_OFFSET",
    "LIFT_PROFILE",
    "LIFT_REACH",
    "LIFT_SIN",
    "LIFT_TOP_R",
    "LIFT_W",
    "MODEL",
    "MU",
    "MU_ROLL",
    "N_BINS",
    "N_C",
    "N_CB",
    "N_EV",
    "N_IP",
    "N_LIFT",
    "N_ORD",
    "N_P",
    "N_PF",
    "N_PK",
    "N_WI",
    "N_WR",
    "OMEGA",
    "PC0",
    "PC1",
    "PC2",
    "PC3",
    "PF_C",
    "PF_F",
    "PF_M",
    "PH_COMPRESS",
    "PH_REBOUND",
    "PH_SUSTAINED",
    "PK_M",
    "PK_R",
    "PK_V",
    "PK_W",
    "PK_X",
    "RADIUS",
    "REC_PAD",
    "REC_PER_BALL",
    "SKIN",
    "TWO_PI",
    "WALL_END0",
    "WALL_END1",
    "WALL_LIFTER0",
    "WALL_SHELL",
    "WC0",
    "WC1",
    "WC2",
    "WC3",
    "WI_BIN",
    "WI_K",
    "WI_PH",
    "WI_WID",
    "WR_A",
    "WR_B",
    "WR_C",
    "WR_D",
    "WR_FR",
    "WR_TQ",
    "ZETA_N",
    "ZETA_T",
]
