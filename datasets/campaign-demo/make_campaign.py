#!/usr/bin/env python3
"""make_campaign.py: writes the demo campaign of this folder (run from the repository root,
after `make`): 16 swept-sine tests of an arm with a known truth, in three instrument styles.

Each test's response comes from the model itself (`flexid simulate --sweep`, no noise, modal
damping ZETA of that test), in Hz. Then, as a lab would see it:
  - magnitude noise (relative, normal, NOISE) and phase noise (normal, NOISE radians), seeded;
  - tests 2 and 9 stood on a stand with its own resonance at 9.7 Hz (a sharp extra mode added
    to the response), which the manifest excludes as 9.5-9.9;
  - test 15 swept only 0.5 to 11 Hz: its band cuts off the modes above;
  - tests 1-6 are network-analyser exports (quoted preamble, "Frequency (Hz)", dB, degrees),
    tests 7-11 European spreadsheet exports (semicolons, decimal commas, Re/Im), tests 12-16
    data-logger files (tab-separated, descending frequency, linear |H|, phase in radians, no
    frequency unit in the header: the manifest's unit column says Hz).
The files are committed; this script is how they were made (python3, standard library only).
"""
import cmath
import math
import os
import random
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
FLEXID = os.environ.get('FLEXID', 'build/flexid')
TRUTH = {'k': 0.82, 'kt': 0.55, 'm': 0.41, 'jtip': 0.038, 'omega': 7.9}
NOISE = 0.01
POINTS = 1500
STAND = (9.7, 0.004, 0.02)   # the stand's resonance: Hz, damping, strength against the peak response

# test id, angles, braked joints, input, output, damping, band (Hz)
TESTS = [
    ('t01', (0, 60, 60), '2 3', 'tau1', 'tip.at', 0.012, (0.5, 25)),
    ('t02', (0, 90, 0), '2 3', 'tau1', 'tip.at', 0.010, (0.5, 25)),
    ('t03', (0, 120, -60), '2 3', 'tau1', 'elbow.at', 0.015, (0.5, 25)),
    ('t04', (0, 45, 90), '2 3', 'tau1', 'tip.at', 0.011, (0.5, 25)),
    ('t05', (0, 60, 60), '1', 'tau2', 'tip.ar', 0.013, (0.5, 25)),
    ('t06', (0, 90, 0), '1', 'tau2', 'tip.ar', 0.009, (0.5, 25)),
    ('t07', (0, 120, -60), '1', 'tau2', 'elbow.ar', 0.014, (0.5, 25)),
    ('t08', (0, 30, 120), '1 2', 'tau3', 'tip.ar', 0.012, (0.5, 25)),
    ('t09', (0, 75, -45), '', 'tau1', 'tip.at', 0.010, (0.5, 25)),
    ('t10', (0, 100, 30), '', 'tau2', 'tip.ar', 0.016, (0.5, 25)),
    ('t11', (0, 60, 60), '', 'tau3', 'tip.ar', 0.011, (0.5, 25)),
    ('t12', (0, 135, -90), '2 3', 'tau1', 'tip.at', 0.013, (0.5, 25)),
    ('t13', (0, 80, 40), '1', 'tau2', 'elbow.ar', 0.010, (0.5, 25)),
    ('t14', (0, 150, -120), '1', 'tau3', 'tip.ar', 0.012, (0.5, 25)),
    ('t15', (0, 50, 100), '2 3', 'tau1', 'elbow.at', 0.011, (0.5, 11)),
    ('t16', (0, 110, -30), '3', 'tau2', 'tip.ar', 0.014, (0.5, 25)),
]
STAND_TESTS = ('t02', 't09')


def model_response(t):
    tid, at, lock, inp, out, zeta, band = t
    cmd = [FLEXID, 'simulate', '--sweep', '--at', ','.join('%g' % a for a in at), '--input', inp, '--output', out,
           '--zeta', '%g' % zeta, '--from', '%g' % band[0], '--to', '%g' % band[1], '--points', str(POINTS),
           '--unit', 'hz']
    if lock:
        cmd += ['--lock', lock.replace(' ', ',')]
    for name, value in TRUTH.items():
        cmd += ['--set', '%s=%g' % (name, value)]
    text = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rows = [line.split(',') for line in text.splitlines() if line and line[0].isdigit()]
    return ' '.join(cmd[1:]), [(float(f), float(m) * cmath.exp(1j * math.radians(float(p)))) for f, m, p in rows]


def lab(tid, points, rng):
    """The response as measured: the stand's resonance where it stood on it, then the noise."""
    peak = max(abs(h) for _, h in points)
    out = []
    for f, h in points:
        if tid in STAND_TESTS:
            f0, z0, a0 = STAND
            r = f / f0
            h += a0 * peak * 2 * z0 / (1 - r * r + 2j * z0 * r)
        h = h * (1 + NOISE * rng.gauss(0, 1)) * cmath.exp(1j * NOISE * rng.gauss(0, 1))
        out.append((f, h))
    return out


def vna(tid, cmd, points):
    head = ('"Network analyser VA-2, serial 1187"\n"Test %s: %s"\n"Excitation: swept sine, %d points"\n\n'
            '"Frequency (Hz)","Magnitude (dB)","Phase (deg)"\n' % (tid, 'flexid ' + cmd.split(' --set')[0], len(points)))
    return head + ''.join('"%.8g","%.6f","%.4f"\n' % (f, 20 * math.log10(abs(h)), math.degrees(cmath.phase(h)))
                          for f, h in points)


def european(tid, cmd, points):
    head = 'Messprotokoll;%s\nBediener;L. Keller\nFrequency [Hz];Re(H);Im(H)\n' % tid
    return head + ''.join(('%.8g;%.9g;%.9g\n' % (f, h.real, h.imag)).replace('.', ',') for f, h in points)


def logger(tid, cmd, points):
    head = 'Data logger DL-8 export\nrun\t%s\nfreq\t|H|\tphase (rad)\n' % tid
    return head + ''.join('%.8g\t%.9g\t%.7f\n' % (f, abs(h), cmath.phase(h)) for f, h in reversed(points))


def main():
    rng = random.Random(20261216)
    manifest = ['test,sweep,theta1_deg,theta2_deg,theta3_deg,lock,input,output,unit,exclude']
    for i, t in enumerate(TESTS):
        tid, at, lock, inp, out = t[:5]
        cmd, points = model_response(t)
        points = lab(tid, points, rng)
        style, ext, unit = (vna, 'csv', '') if i < 6 else (european, 'csv', '') if i < 11 else (logger, 'txt', 'Hz')
        name = 'sweeps/%s.%s' % (tid, ext)
        os.makedirs(os.path.join(HERE, 'sweeps'), exist_ok=True)
        with open(os.path.join(HERE, name), 'w', encoding='utf-8') as fp:
            fp.write(style(tid, cmd, points))
        exclude = '9.5-9.9' if tid in STAND_TESTS else ''
        manifest.append('%s,%s,%s,%s,%s,%s,%s,%s' % (tid, name, ','.join('%g' % a for a in at), lock, inp, out, unit,
                                                     exclude))
    with open(os.path.join(HERE, 'manifest.csv'), 'w', encoding='utf-8') as fp:
        fp.write('\n'.join(manifest) + '\n')


if __name__ == '__main__':
    main()
