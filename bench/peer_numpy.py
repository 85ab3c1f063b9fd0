#!/usr/bin/env python3
"""peer_numpy.py: the yardstick of `make bench`: `flexid freq --configs FILE --format csv` written
the way a numpy user would write it, batched over the configurations, for the reference arm
(arms/reference.arm, gravity 0): the chain's frames, the bodies' Jacobians in closed form (axis x
lever arm, frame axes), M and K, static condensation of the directions without inertia, the
eigenproblem, families from each mode's tangential share of kinetic energy, the same CSV.

    peer_numpy.py CONFIGS.csv [--arm arms/reference.arm] [--check FLEXID_OUTPUT.csv]

--check compares its frequencies with flexid's (relative 1e-9 for flexible modes, rigid modes
exactly 0; flexid prints 10 digits, which alone can differ by 5e-10), its families and its
tangential shares, and exits 1 when the frequencies or the mode counts differ. Independent of flexid's code: numpy's
eigh and solve where flexid runs a pivoted Cholesky and Jacobi rotations; the finite
eigenvalues of the singular pencil (K, M) do not depend on the basis the massless directions are
condensed in.
"""
import csv
import sys

import numpy as np

MASSLESS_TOL = 1e-10   # as the model: inertia below 1e-10 of the largest diagonal of M
RIGID_TOL = 1e-12      # eigenvalues below 1e-12 of the largest are rigid modes (exact 0)


def read_params(path):
    values = {}
    with open(path) as f:
        for line in f:
            words = line.split("#")[0].split()
            if len(words) == 3 and words[0] == "param":
                values[words[1]] = float(words[2])
    return values


def rotation(axis, angle):
    """Batched rotation about frame axis 0, 1, 2 by angle (radians): (B, 3, 3)."""
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    a, b, d = axis, (axis + 1) % 3, (axis + 2) % 3
    r[:, a, a] = 1
    r[:, b, b] = c
    r[:, d, d] = c
    r[:, d, b] = s
    r[:, b, d] = -s
    return r


def model(theta_deg, p):
    """Frequencies (B, 13, ascending, NaN past the mode count) and families (B, 13) of the
    reference arm at theta_deg (B, 3)."""
    B, n = theta_deg.shape[0], 13
    th = np.radians(theta_deg)
    u = np.zeros((B, n, 3))   # per coordinate: world axis (rotation) or direction (translation)
    o = np.zeros((B, n, 3))   # pivot
    R = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
    pos = np.zeros((B, 3))
    kind = ["joint", "joint", "trans", "trans", "rot", "rot", "rot", "joint", "trans", "trans", "rot", "rot", "rot"]
    frame_axis = [2, 1, 1, 2, 0, 1, 2, 1, 1, 2, 0, 1, 2]
    # joint th1 about z
    u[:, 0] = R[:, :, 2]
    R = R @ rotation(2, th[:, 0])
    pos = pos + R @ np.array([0, 0, 1.0])          # rigid z=1
    u[:, 1], o[:, 1] = R[:, :, 1], pos              # joint th2 about y, offset -90 deg
    R = R @ rotation(1, th[:, 1] - np.pi / 2)
    pos = pos + R @ np.array([p["l"], 0, 0])        # flex 2: vy2 vz2 phx2 phy2 phz2 at its end
    for c in range(2, 7):
        u[:, c], o[:, c] = R[:, :, frame_axis[c]], pos
    body_pos, body_rot = [pos.copy()], [R.copy()]   # elbow
    u[:, 7], o[:, 7] = R[:, :, 1], pos              # joint th3 about y
    R = R @ rotation(1, th[:, 2])
    pos = pos + R @ np.array([1.0, 0, 0])           # flex 3
    for c in range(8, 13):
        u[:, c], o[:, c] = R[:, :, frame_axis[c]], pos
    body_pos.append(pos.copy())                     # tip
    body_rot.append(R.copy())
    bodies = [(p["m"], np.zeros(3), 7), (1.0, np.array([0, p["jtip"], p["jtip"]]), 13)]

    # Jacobians in closed form and M
    M = np.zeros((B, n, n))
    for c, j in ((0, "j1"), (1, "j2"), (7, "j3")):
        M[:, c, c] += p[j]
    jv_all, jw_all = [], []
    for (mass, inertia, upstream), bp, br in zip(bodies, body_pos, body_rot):
        jv = np.zeros((B, 3, n))
        jw = np.zeros((B, 3, n))
        for c in range(upstream):
            if kind[c] == "trans":
                jv[:, :, c] = u[:, c]
            else:
                jv[:, :, c] = np.cross(u[:, c], bp - o[:, c])
                jw[:, :, c] = u[:, c]
        M += mass * np.einsum("bki,bkj->bij", jv, jv)
        if inertia.any():
            iw = br @ (inertia[:, None] * np.swapaxes(br, 1, 2))   # R I R^T
            M += np.einsum("bki,bkl,blj->bij", jw, iw, jw)
        jv_all.append(jv)
        jw_all.append(jw)

    # K: the cantilever blocks of links 2 and 3, constant in the configuration
    K = np.zeros((n, n))
    for first, length, kb, kt in ((2, p["l"], p["k"], p["kt"]), (8, 1.0, 1.0, p["kt3"])):
        vy, vz, px, py, pz = range(first, first + 5)
        K[vy, vy] += 12 * kb
        K[pz, pz] += 4 * length * length * kb
        K[vy, pz] += -6 * length * kb
        K[pz, vy] += -6 * length * kb
        K[vz, vz] += 12 * kb
        K[py, py] += 4 * length * length * kb
        K[vz, py] += 6 * length * kb
        K[py, vz] += 6 * length * kb
        K[px, px] += kt

    # condensation in M's eigenbasis: U (inertia) and Z (none), Kc = Kuu - Kuz Kzz^-1 Kzu
    mmax = np.max(np.diagonal(M, axis1=1, axis2=2), axis=1)
    d, V = np.linalg.eigh(M)
    um = d > MASSLESS_TOL * mmax[:, None]
    zm = ~um
    Kp = np.swapaxes(V, 1, 2) @ K @ V
    A = Kp * (zm[:, :, None] & zm[:, None, :]) + np.einsum("bi,ij->bij", um.astype(float), np.eye(n))
    Y = np.linalg.solve(A, Kp * (zm[:, :, None] & um[:, None, :]))   # [0; Kzz^-1 Kzu]
    Kc = (Kp - Kp @ (zm[:, :, None] * Y)) * (um[:, :, None] & um[:, None, :])
    dh = np.where(um, 1 / np.sqrt(np.where(um, d, 1)), 0)
    S = dh[:, :, None] * Kc * dh[:, None, :]
    marker = -1 - np.max(np.abs(S), axis=(1, 2))   # the Z directions, below every eigenvalue
    S += marker[:, None, None] * np.einsum("bi,ij->bij", zm.astype(float), np.eye(n))
    lam, Wv = np.linalg.eigh(S)
    nz = zm.sum(axis=1)
    # mode shapes in full coordinates (mass-normalized): q = V [a; -Y a], a = D^-1/2 w
    a = dh[:, :, None] * Wv
    phi = V @ (a - Y @ a)

    # rigid modes exactly 0, against the largest eigenvalue or K's scale over M's
    kmax = np.max(np.abs(np.diagonal(K)))
    keep = np.arange(n)[None, :] >= nz[:, None]
    lam = np.where(keep, lam, np.nan)
    lmax = np.maximum(np.nanmax(np.abs(lam), axis=1), kmax / mmax)
    lam = np.where(np.abs(lam) <= RIGID_TOL * lmax[:, None], 0.0, lam)
    freq = np.where(lam >= 0, np.sqrt(np.abs(lam)), -np.sqrt(np.abs(lam)))

    # tangential share of kinetic energy: the plane's normal is the second joint's axis
    normal = u[:, 1]
    ET = np.zeros((B, n, n))   # quadratic form of the tangential energy in q
    for c, j in ((0, "j1"), (1, "j2"), (7, "j3")):
        cls_t = np.abs(np.einsum("bk,bk->b", u[:, c], normal)) < 1e-9   # a rotation out of the plane
        ET[:, c, c] += p[j] * cls_t
    for (mass, inertia, upstream), jv, jw in zip(bodies, jv_all, jw_all):
        vn = np.einsum("bk,bkj->bj", normal, jv)
        ET += mass * vn[:, :, None] * vn[:, None, :]
        ibar = inertia.sum() / 3
        if ibar:
            wn = np.einsum("bk,bkj->bj", normal, jw)
            ET += ibar * (np.einsum("bki,bkj->bij", jw, jw) - wn[:, :, None] * wn[:, None, :])
    share = np.einsum("bim,bij,bjm->bm", phi, ET, phi)
    total = np.einsum("bim,bij,bjm->bm", phi, M, phi)   # 1 for a mass-normalized mode
    tshare = share / np.where(total > 0, total, 1)
    tshare = np.where(tshare < 1e-12, 0.0, np.where(tshare > 1 - 1e-12, 1.0, tshare))   # a pure family is exact
    fam = np.where(share >= 0.5 * total, "t", "r")
    # rigid modes form one degenerate cluster whose basis eigh chooses freely: its tangential
    # energy's trace counts the tangential ones, listed first as the model's blocks list them
    rigid = keep & (lam == 0)
    nt_rigid = np.rint(np.where(rigid, share / np.where(total > 0, total, 1), 0).sum(axis=1)).astype(int)
    rank = np.cumsum(rigid, axis=1)
    fam = np.where(rigid, np.where(rank <= nt_rigid[:, None], "t", "r"), fam)
    tshare = np.where(rigid, (fam == "t").astype(float), tshare)

    # drop the Z slots: each row's modes first, NaN after
    order = np.argsort(~keep, axis=1, kind="stable")
    freq = np.take_along_axis(freq, order, axis=1)
    fam = np.take_along_axis(fam, order, axis=1)
    tshare = np.take_along_axis(tshare, order, axis=1)
    nmodes = keep.sum(axis=1)
    return freq, fam, tshare, nmodes


def main(argv):
    if len(argv) < 2 or argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        return 2
    arm, check = "arms/reference.arm", None
    args = argv[2:]
    while args:
        if args[0] == "--arm" and len(args) > 1:
            arm, args = args[1], args[2:]
        elif args[0] == "--check" and len(args) > 1:
            check, args = args[1], args[2:]
        else:
            sys.stderr.write("peer_numpy.py: unknown argument %s\n" % args[0])
            return 2
    p = read_params(arm)
    with open(argv[1], newline="") as f:
        rows = list(csv.reader(line for line in f if not line.lstrip().startswith("#")))
    head = rows[0]
    cols = [head.index("config")] + [head.index("theta%d_deg" % j) for j in (1, 2, 3)]
    ids = [r[cols[0]] for r in rows[1:]]
    text_deg = [[r[c] for c in cols[1:]] for r in rows[1:]]
    deg = np.array(text_deg, dtype=float)
    freq, fam, tshare, nmodes = model(deg, p)

    if check:
        return compare(check, ids, freq, fam, tshare, nmodes)
    out = ["config,theta1_deg,theta2_deg,theta3_deg,mode,family,freq,mode_label,tshare"]
    for i, cid in enumerate(ids):
        prefix = "%s,%.10g,%.10g,%.10g" % (cid, deg[i, 0], deg[i, 1], deg[i, 2])
        count = {"t": 0, "r": 0}
        for m in range(nmodes[i]):
            f, c = freq[i, m], fam[i, m]
            label = ""
            if f != 0:
                count[c] += 1
                label = "%s%d" % (c.upper(), count[c])
            out.append("%s,%d,%s,%.10g,%s,%.6g" % (prefix, m + 1, c, f, label, tshare[i, m]))
    sys.stdout.write("\n".join(out) + "\n")
    return 0


def compare(path, ids, freq, fam, tshare, nmodes):
    """flexid's CSV against the peer's numbers: frequencies, families, energy shares."""
    theirs = {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        for r in reader:
            theirs.setdefault(r["config"], []).append((float(r["freq"]), r["family"], float(r.get("tshare") or "nan")))
    worst, bad_count, fam_diff, modes, share_worst = 0.0, 0, 0, 0, 0.0
    for i, cid in enumerate(ids):
        t = theirs.get(cid, [])
        if len(t) != nmodes[i]:
            bad_count += 1
            continue
        for m, (f, c, ts) in enumerate(t):
            mine = freq[i, m]
            modes += 1
            if f == 0 or mine == 0:
                rel = 0.0 if f == mine else 1.0
            else:
                rel = abs(mine - f) / abs(f)
            worst = max(worst, rel)
            fam_diff += c != fam[i, m]
            if ts == ts:   # flexid prints the share (%.6g)
                share_worst = max(share_worst, abs(ts - tshare[i, m]))
    print("peer against flexid: %d configurations, %d modes; %d configurations with another mode count; "
          "largest relative frequency difference %.3g (want <= 1e-9); %d families differ; largest "
          "tangential-share difference %.2g" % (len(ids), modes, bad_count, worst, fam_diff, share_worst))
    return 0 if bad_count == 0 and worst <= 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
