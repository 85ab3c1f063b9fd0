#!/usr/bin/env python3
"""make_sweeps.py: writes the sample sweep files of tests/data/sweeps (run from anywhere).

One response, two lightly damped modes (12 Hz, zeta 0.02; 47 Hz, zeta 0.015), receptance-like:
    H(f) = sum_k r_k w_k^2 / (w_k^2 - w^2 + 2 i zeta_k w_k w),  w = 2 pi f,
on 150 points f = 2 * 1.025^i Hz, written once plainly (reference.csv) and once in each of the
styles instruments export, so that test_sweep and test_sweep_cli can check that every style
reads to the same numbers. The files are committed; this script is how they were made.
"""
import cmath
import math
import os

MODES = ((12.0, 1.0, 0.02), (47.0, 0.6, 0.015))
FREQS = [2 * 1.025 ** i for i in range(150)]
HERE = os.path.dirname(os.path.abspath(__file__))


def response(f):
    w = 2 * math.pi * f
    return sum(r * (2 * math.pi * fk) ** 2 / ((2 * math.pi * fk) ** 2 - w * w + 2j * z * (2 * math.pi * fk) * w)
               for fk, r, z in MODES)


def db(h):
    return 20 * math.log10(abs(h))


def deg(h):
    return math.degrees(cmath.phase(h))


def write(name, text, newline='\n'):
    with open(os.path.join(HERE, name), 'w', encoding='utf-8', newline='') as out:
        out.write(text.replace('\n', newline))


def rows(fmt, freqs=FREQS):
    return ''.join(fmt(f, response(f)) for f in freqs)


comma = lambda s: s.replace('.', ',')

# the plain reference: the original sweep format (no unit: read as Hz by the tests)
write('reference.csv', 'freq,magnitude,phase_deg\n'
      + rows(lambda f, h: '%.12g,%.12g,%.10g\n' % (f, abs(h), deg(h))))
# a network analyser: BOM, CRLF, a quoted preamble (one line with a comma inside its quotes),
# a blank line, every field quoted
write('vna.csv', '\ufeff"Analyzer X200, serial 4711"\n"Trace: S21 log mag / phase"\n"Date: 2026-01-02 10:32"\n\n'
      '"Frequency (Hz)","Magnitude (dB)","Phase (deg)"\n'
      + rows(lambda f, h: '"%.10g","%.8f","%.6f"\n' % (f, db(h), deg(h))), '\r\n')
# a European export: semicolons, decimal commas, a preamble without '#', brackets and a degree sign
write('european.csv', 'Messung;Versuch 3\nDatum;02.01.2026\nKanal;2\n'
      'Frequency [Hz];Amplitude [dB];Phase [\u00b0]\n'
      + rows(lambda f, h: comma('%.10g;%.8f;%.6f\n' % (f, db(h), deg(h)))))
# real and imaginary parts, tab-separated, a '#' preamble
write('complex.tsv', '# FRF export, channel 2 / channel 1\n# window: none\nf (Hz)\tRe(H)\tIm(H)\n'
      + rows(lambda f, h: '%.10g\t%.12g\t%.12g\n' % (f, h.real, h.imag)))
# a sweep that runs downward, in rad/s with the phase in radians, upper-case names
write('descending.csv', 'FREQ (RAD/S),MAG,PHASE (RAD)\n'
      + rows(lambda f, h: '%.12g,%.12g,%.12g\n' % (2 * math.pi * f, abs(h), cmath.phase(h)), FREQS[::-1]))
# the names of the interface's campaign section (freq_hz, mag_db, phase_deg)
write('underscore.csv', 'freq_hz,mag_db,phase_deg\n'
      + rows(lambda f, h: '%.10g,%.8f,%.6f\n' % (f, db(h), deg(h))))
# exactly as `flexid bode --format csv` writes it: no unit on freq (the caller's unit), dB
write('bode.csv', 'freq,magnitude_db,phase_deg\n'
      + rows(lambda f, h: '%.10g,%.8g,%.6g\n' % (f, db(h), deg(h))))
# a data logger: a bare preamble (commas and an inch mark in it), kHz, mixed case, |H| linear
write('logger.txt', 'Test log 12\nOperator: A. Smith, shift 2, bench B\nSensor: 1/4" tip accelerometer\n'
      'Freq [kHz],|H| [lin],Phase_Deg\n'
      + rows(lambda f, h: '%.12g,%.12g,%.10g\n' % (f / 1000, abs(h), deg(h))))
# semicolons with a trailing delimiter, decimal commas, Real/Imag and a column not used
write('trailing.csv', 'Frequency (Hz);Real;Imag;Coherence;\n'
      + rows(lambda f, h: comma('%.10g;%.12g;%.12g;0.99;\n' % (f, h.real, h.imag))))
