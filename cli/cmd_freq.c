/* cmd_freq.c: `flexid freq` (natural frequencies and families at configurations, docs/cli.md)
 * and `flexid sweep` (the same along an ordered path of configurations, with track ids that follow each mode's
 * shape across crossings, docs/model.md, "Frequencies and families"). */
#include "cli.h"
#include "commands.h"
#include "figures.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

enum { OPT_FROM = 2000, OPT_TO, OPT_STEPS, OPT_PLOT };

static const char freq_usage[] =
    "usage: flexid freq [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                   (--at TH1,TH2,TH3 | --configs FILE) [--lock J[,J...]]\n"
    "                   [--unit norm|Hz|rad/s] [--format table|csv] [--threads N]\n"
    "\n"
    "Natural frequencies and mode families (t tangential, r radial) of the arm linearized at\n"
    "each configuration (under gravity at its static equilibrium: `flexid kin` prints the sag);\n"
    "rigid modes print 0, an unstable mode (gravity) prints minus its growth rate. A buckled\n"
    "arm (no stable equilibrium) fails with exit status 1. Angles in degrees, one per joint.\n"
    "\n"
    "  --arm FILE        arm description (docs/arm-format.md); default: the reference arm\n"
    "  --set NAME=VALUE  override a named parameter (repeatable)\n"
    "  --params-in FILE  set the parameters of a `fit --params-out` CSV (before --set)\n"
    "  --at A,B,C        one configuration\n"
    "  --configs FILE    CSV: config,theta1_deg,theta2_deg,theta3_deg[,lock] (- = stdin)\n"
    "  --lock J,...      lock joints (added to a row's lock column)\n"
    "  --unit U          norm (multiples of omega, default), Hz or rad/s\n"
    "  --format F        table (default) or csv: config,theta*_deg,mode,family,freq,\n"
    "                    mode_label,tshare (mode_label: T1, R1, flexible modes counted by\n"
    "                    family; tshare: the tangential share of the mode's kinetic energy,\n"
    "                    0..1, the family is t from 0.5 up)\n"
    "  --threads N       worker threads (default: one per core; the output is the same)\n"
    "\n"
    "A --configs file is read to its end before anything is printed: bad input prints no\n"
    "data at all.\n"
    "\n"
    "Locking a joint brakes its rotor: a rigid joint's angle is held (a joint without a gear,\n"
    "or with gear=inf); behind a compliant gear (finite gear=) the link side still moves on\n"
    "the gear spring.\n";

static const char sweep_usage[] =
    "usage: flexid sweep [--arm FILE] [--set NAME=VALUE]... [--params-in FILE]\n"
    "                    (--configs FILE | --from A,B,C --to A,B,C --steps N)\n"
    "                    [--lock J[,J...]] [--unit norm|Hz|rad/s] [--format table|csv]\n"
    "                    [--plot FILE.svg|FILE.png] [--threads N]\n"
    "\n"
    "Frequencies along an ordered sweep of configurations, with a track id per mode that\n"
    "follows its shape (mass-weighted MAC between neighbours, optimal assignment), so that\n"
    "crossing branches keep their ids. Output: the columns of `flexid freq` and `track`.\n"
    "`--steps N` gives N configurations from --from to --to inclusive (N >= 2).\n"
    "`--plot FILE.svg|FILE.png` draws the frequencies along the sweep, one line per track,\n"
    "coloured by family and labelled with its id (the paper's Table 2 as a picture, crossings\n"
    "visible), against the angle that moves most (or the row of --configs); rigid modes are\n"
    "not drawn. `--threads N` spreads the path over N threads (default: one per core): each\n"
    "block of it is tracked on its own and joined to the one before by tracking its first\n"
    "point from there, so the ids are those of one tracker along the whole path.\n";

/* Configurations go through in chunks of CHUNK rows, evaluated by the workers, each on its own
 * contiguous share, then printed in row order; so the output is the same whatever the number
 * of threads, and the chunk's buffers are reused. A --configs file is read once and checked
 * completely before anything is printed (bad input prints no data at all): its rows are kept
 * in a compact binary form (id, angles, locks: a few dozen bytes a row, a tenth of what they
 * print), in memory up to MEM_INPUT bytes and beyond that in an unlinked temporary file, so
 * memory stays bounded whatever the file's length. */
enum { CHUNK = 4096, MEM_INPUT = 64 << 20, ERRLEN = 4608 + 128 };

typedef struct freq_run_s freq_run;

/* One block of a chunk's rows, evaluated by whichever worker takes it: its text, and for
 * `sweep` the tracker's state at its end and the map from that tracker's ids to the sweep's
 * (a block starts from a fresh tracker). */
typedef struct {
    flex_tracker *tracker;
    fio_text text;
    int *map;                    /* local track id -> global one (0: not yet seen) */
    int map_cap;
    int fail_row, fail_status;   /* first failing row of the block (-1 none), its exit status */
    char err[ERRLEN];
} freq_worker;

/* A few blocks per thread, so that a thread slowed by other work takes fewer. */
enum { BLOCKS_PER_THREAD = 4, MAX_BLOCKS = IDENT_MAX_THREADS };

struct freq_run_s {
    const cli_model_opts *o;
    flex_arm *arm;
    unsigned base_locks;
    double unit;
    int njoints, nmax, threads, nblocks, max_nblocks, sweep;   /* max_nblocks: the most any chunk used */
    /* the chunk: rows, then results */
    int n;
    long first;                  /* global index of the chunk's first row */
    fio_text ids;                /* NUL-separated ids */
    int id_off[CHUNK];
    double *deg, *x;             /* n x njoints angles (degrees); abscissa for --plot */
    unsigned locks[CHUNK];
    int nm[CHUNK];
    double *freq, *tshare;       /* n x nmax: frequencies, tangential shares of kinetic energy */
    flex_family *fam;
    int *track;                  /* n x nmax: the workers' ids, then the sweep's */
    int limit;                   /* rows of the chunk that print (before the first failure) */
    freq_worker w[MAX_BLOCKS];
    flex_ws *wws[IDENT_MAX_THREADS];          /* per thread: workspace, tracker */
    flex_tracker *wtracker[IDENT_MAX_THREADS];
    /* `sweep`: the state at the end of the rows already printed, and the ids given so far */
    flex_ws *ws;                 /* the main thread's, for the joins between shares */
    flex_tracker *boundary;
    int *boundary_map, boundary_map_cap, have_boundary, next_id;
    /* for --plot: one entry per printed mode */
    int keep, nkept, cap;
    double *kx, *kf;
    int *kid;
    char *kfam;
};

static int keep_mode(freq_run *r, double x, double f, int id, char fam)
{
    if (r->nkept == r->cap) {
        int cap = r->cap ? 2 * r->cap : 1024;
        double *kx = realloc(r->kx, (size_t)cap * sizeof *kx);
        if (kx) r->kx = kx;
        double *kf = realloc(r->kf, (size_t)cap * sizeof *kf);
        if (kf) r->kf = kf;
        int *kid = realloc(r->kid, (size_t)cap * sizeof *kid);
        if (kid) r->kid = kid;
        char *kfam = realloc(r->kfam, (size_t)cap);
        if (kfam) r->kfam = kfam;
        if (!kx || !kf || !kid || !kfam) return -1;
        r->cap = cap;
    }
    r->kx[r->nkept] = x;
    r->kf[r->nkept] = f;
    r->kid[r->nkept] = id;
    r->kfam[r->nkept++] = fam;
    return 0;
}

/* The path of configurations as a picture: one line per track id, coloured by its family, its
 * id written at its end; rigid modes (exact zeros) are not drawn. */
static int plot_path(const freq_run *r, const cli_out *path, const char *title, const char *xlabel, char *err, size_t errlen)
{
    int maxid = 0, rc = -1;
    for (int i = 0; i < r->nkept; i++) maxid = r->kid[i] > maxid ? r->kid[i] : maxid;
    plot_series *series = calloc((size_t)maxid + 1, sizeof *series);
    plot_text *texts = calloc((size_t)maxid + 1, sizeof *texts);
    char (*ids)[16] = calloc((size_t)maxid + 1, sizeof *ids);
    double *xs = malloc((size_t)r->nkept * sizeof *xs), *fs = malloc((size_t)r->nkept * sizeof *fs);
    if (!series || !texts || !ids || !xs || !fs) { snprintf(err, errlen, "out of memory"); goto done; }
    double x0 = INFINITY, x1 = -INFINITY;
    for (int i = 0; i < r->nkept; i++) { x0 = fmin(x0, r->kx[i]); x1 = fmax(x1, r->kx[i]); }
    if (!(x1 > x0)) { x0 -= 0.5; x1 += 0.5; }
    int off = 0, ns = 0, labelled_t = 0, labelled_r = 0;
    for (int id = 1; id <= maxid; id++) {   /* points of one track, in path order */
        int n = 0, nt = 0, last = -1;
        for (int i = 0; i < r->nkept; i++)
            if (r->kid[i] == id) {
                xs[off + n] = r->kx[i];
                fs[off + n] = r->kf[i] != 0 ? r->kf[i] : NAN;   /* a rigid mode is no line at 0 */
                if (r->kf[i] != 0) { nt += r->kfam[i] == 't'; last = off + n; }
                n++;
            }
        if (last < 0) continue;
        int t = 2 * nt >= n;
        const char *label = NULL;
        if (t && !labelled_t++) label = "tangential";
        if (!t && !labelled_r++) label = "radial";
        series[ns] = (plot_series){ .label = label, .n = n, .x = xs + off, .y = fs + off, .color = t ? PLOT_T : PLOT_R,
                                    .width = 1.4 };
        snprintf(ids[ns], sizeof ids[ns], "%d", id);
        texts[ns] = (plot_text){ .x = xs[last] + 0.008 * (x1 - x0), .y = fs[last], .text = ids[ns], .color = t ? PLOT_T : PLOT_R };
        ns++;
        off += n;
    }
    if (ns == 0) { snprintf(err, errlen, "%s: no flexible mode to draw (every mode is rigid)", cli_out_name(path)); goto done; }
    char ylabel[64];
    snprintf(ylabel, sizeof ylabel, "frequency [%s]", cli_unit_label(r->o));
    plot_panel panel = { .title = title, .xlabel = xlabel, .ylabel = ylabel, .nseries = ns, .series = series,
                         .ntexts = ns, .texts = texts, .xmin = x0 - 0.02 * (x1 - x0), .xmax = x1 + 0.07 * (x1 - x0) };
    rc = plot_panels(path, 1, &panel, err, errlen);
done:
    free(series);
    free(texts);
    free(ids);
    free(xs);
    free(fs);
    return rc;
}

static void header(const freq_run *r, fio_text *t)
{
    if (r->o->csv) {
        fio_text_puts(t, "config");
        for (int j = 0; j < r->njoints; j++) {
            char name[32];
            snprintf(name, sizeof name, ",theta%d_deg", j + 1);
            fio_text_puts(t, name);
        }
        fio_text_puts(t, r->sweep ? ",mode,family,freq,mode_label,tshare,track\n" : ",mode,family,freq,mode_label,tshare\n");   /* track stays last */
    } else {
        fio_text_pad(t, "config", -10);
        for (int j = 0; j < r->njoints; j++) {
            char name[32];
            snprintf(name, sizeof name, "theta%d", j + 1);
            fio_text_pad(t, name, 11);
        }
        fio_text_puts(t, "  mode label family ");
        fio_text_pad(t, ident_unit_name(r->o->unit), 14);
        fio_text_puts(t, r->sweep ? "  track\n" : "\n");
    }
}

static int emit(freq_run *r, fio_text *t)
{
    (void)r;
    return fio_text_write(t, stdout);
}

/* ---------------------------------------------------------------- rows read and kept */

/* The rows of a --configs file as read: records [id length][id][angles][locks] in an arena,
 * spilled in segments ([byte count][records]) to a temporary file when it fills. */
typedef struct {
    int njoints;
    fio_text arena;
    FILE *spill;
    long nspilled;              /* segments in the file */
    size_t pos;                 /* reading: next record in the arena */
} row_store;

static int store_flush(row_store *s)
{
    if (!s->spill && !(s->spill = tmpfile())) return -1;
    size_t n = s->arena.len;
    if (fwrite(&n, sizeof n, 1, s->spill) != 1 || fwrite(s->arena.data, 1, n, s->spill) != n) return -1;
    s->nspilled++;
    s->arena.len = 0;
    return 0;
}

static int store_add(row_store *s, const char *id, const double *deg, unsigned locks)
{
    size_t len = strlen(id) + 1, need = sizeof len + len + (size_t)s->njoints * sizeof *deg + sizeof locks;
    if (s->arena.len + need > MEM_INPUT && s->arena.len > 0 && store_flush(s)) return -1;
    fio_text_put(&s->arena, (const char *)&len, sizeof len);
    fio_text_put(&s->arena, id, len);   /* with its NUL */
    fio_text_put(&s->arena, (const char *)deg, (size_t)s->njoints * sizeof *deg);
    fio_text_put(&s->arena, (const char *)&locks, sizeof locks);
    return s->arena.failed ? -1 : 0;
}

/* Back to the first row (after the last was added). */
static int store_rewind(row_store *s)
{
    s->pos = 0;
    if (!s->spill) return 0;
    if (s->arena.len > 0 && store_flush(s)) return -1;   /* the tail too, then read segments back */
    s->arena.len = 0;
    return fflush(s->spill) != 0 || fseek(s->spill, 0, SEEK_SET) != 0 ? -1 : 0;
}

/* The next row: 1 a row (*id points into the store until the next call), 0 the end, -1 a read
 * error. */
static int store_next(row_store *s, const char **id, double *deg, unsigned *locks)
{
    if (s->pos >= s->arena.len) {
        if (!s->spill || s->nspilled == 0) return 0;
        size_t n;
        s->arena.len = 0;
        if (fread(&n, sizeof n, 1, s->spill) != 1) return -1;
        char buf[1 << 16];
        for (size_t done = 0; done < n;) {
            size_t k = n - done < sizeof buf ? n - done : sizeof buf;
            if (fread(buf, 1, k, s->spill) != k) return -1;
            fio_text_put(&s->arena, buf, k);
            done += k;
        }
        if (s->arena.failed) return -1;
        s->nspilled--;
        s->pos = 0;
    }
    const char *p = s->arena.data + s->pos;
    size_t len;
    memcpy(&len, p, sizeof len);
    p += sizeof len;
    *id = p;
    p += len;
    memcpy(deg, p, (size_t)s->njoints * sizeof *deg);
    p += (size_t)s->njoints * sizeof *deg;
    memcpy(locks, p, sizeof *locks);
    p += sizeof *locks;
    s->pos = (size_t)(p - s->arena.data);
    return 1;
}

static void store_free(row_store *s)
{
    fio_text_free(&s->arena);
    if (s->spill) fclose(s->spill);
}

/* ---------------------------------------------------------------- the workers */

static void fail_row(freq_worker *w, int i, int status, const char *fmt, const char *a, const char *b)
{
    w->fail_row = i;
    w->fail_status = status;
    snprintf(w->err, sizeof w->err, fmt, a, b);
}

static void evaluate_rows(freq_run *r, freq_worker *w, flex_ws *ws, flex_tracker *tracker, int lo, int hi);

/* Evaluate block b of the chunk on worker t's workspace (and track it from a fresh tracker,
 * whose end state the block keeps). */
static void evaluate_block(void *ctx, int b, int t)
{
    freq_run *r = ctx;
    freq_worker *w = &r->w[b];
    int lo, hi;
    ident_share(r->n, r->nblocks, b, &lo, &hi);
    w->fail_row = -1;
    if (r->sweep) flex_tracker_reset(r->wtracker[t]);
    evaluate_rows(r, w, r->wws[t], r->wtracker[t], lo, hi);
    if (r->sweep && flex_tracker_copy(w->tracker, r->wtracker[t]) && w->fail_row < 0) {
        w->fail_row = lo;
        w->fail_status = EXIT_COMPUTE;
        snprintf(w->err, sizeof w->err, "mode tracking failed");
    }
}

static void evaluate_rows(freq_run *r, freq_worker *w, flex_ws *ws, flex_tracker *tracker, int lo, int hi)
{
    for (int i = lo; i < hi; i++) {
        const char *id = r->ids.data + r->id_off[i];
        double th[FLEX_MAX_JOINTS];
        for (int j = 0; j < r->njoints; j++) th[j] = cli_rad(r->deg[(size_t)i * (size_t)r->njoints + (size_t)j]);
        if (flex_ws_set_locks(ws, r->locks[i] | r->base_locks) != FLEX_OK) {
            fail_row(w, i, EXIT_USAGE, "%s%s", "", flex_ws_errmsg(ws));
            return;
        }
        if (flex_eval(ws, th, r->sweep ? FLEX_WANT_SHAPES : 0) != FLEX_OK) {
            fail_row(w, i, EXIT_COMPUTE, "config %s: %s", id, flex_ws_errmsg(ws));
            return;
        }
        int *ids = &r->track[(size_t)i * (size_t)r->nmax];
        if (r->sweep && flex_tracker_step(tracker, ws, ids) != FLEX_OK) {
            fail_row(w, i, EXIT_COMPUTE, "config %s: %s", id, "mode tracking failed");
            return;
        }
        int nm = flex_nmodes(ws);
        r->nm[i] = nm;
        memcpy(&r->freq[(size_t)i * (size_t)r->nmax], flex_freqs(ws), (size_t)nm * sizeof(double));
        memcpy(&r->fam[(size_t)i * (size_t)r->nmax], flex_families(ws), (size_t)nm * sizeof(flex_family));
        for (int m = 0; m < nm; m++) flex_mode_tshare(ws, m, &r->tshare[(size_t)i * (size_t)r->nmax + (size_t)m]);
    }
}

/* Print block b's rows before the first failure. The columns of a configuration (id, angles)
 * are formatted once, then copied into each of its mode rows. */
static void format_block(void *ctx, int b, int t)
{
    (void)t;
    freq_run *r = ctx;
    freq_worker *w = &r->w[b];
    int lo, hi, csv = r->o->csv;
    ident_share(r->n, r->nblocks, b, &lo, &hi);
    if (hi > r->limit) hi = r->limit;
    fio_text prefix = { 0 };
    for (int i = lo; i < hi; i++) {
        const double *deg = &r->deg[(size_t)i * (size_t)r->njoints], *freq = &r->freq[(size_t)i * (size_t)r->nmax];
        const flex_family *fam = &r->fam[(size_t)i * (size_t)r->nmax];
        const int *ids = &r->track[(size_t)i * (size_t)r->nmax];
        const char *id = r->ids.data + r->id_off[i];
        prefix.len = 0;
        if (csv) fio_text_csv_field(&prefix, id);
        else fio_text_pad(&prefix, id, -10);
        for (int j = 0; j < r->njoints; j++) {
            fio_text_char(&prefix, csv ? ',' : ' ');
            if (csv) fio_text_g(&prefix, deg[j], 10);
            else fio_text_f(&prefix, deg[j], 10, 4);
        }
        for (int m = 0; m < r->nm[i]; m++) {
            double f = freq[m] * r->unit;
            char fc = (char)fam[m], label[16] = "";
            int l = ident_mode_label(r->nm[i], freq, fam, m);   /* T1, R2: rigid modes not counted */
            if (l > 0) {   /* "%c%d" without printf; l <= FLEX_MAX_COORDS, two digits */
                int k = 0;
                label[k++] = fc == 't' ? 'T' : 'R';
                if (l >= 10) label[k++] = (char)('0' + l / 10 % 10);
                label[k++] = (char)('0' + l % 10);
                label[k] = '\0';
            }
            fio_text_put(&w->text, prefix.data, prefix.len);
            if (csv) {   /* the row's own columns in a local buffer, appended at once */
                char row[160];
                int k = 0;
                row[k++] = ',';
                k += fio_format_long(row + k, 24, m + 1);
                row[k++] = ',';
                row[k++] = fc;
                row[k++] = ',';
                k += fio_format_g(row + k, 64, f, 10);   /* at most 17 bytes for %.10g */
                row[k++] = ',';
                for (const char *c = label; *c; c++) row[k++] = *c;
                row[k++] = ',';
                k += fio_format_g(row + k, 64, r->tshare[(size_t)i * (size_t)r->nmax + (size_t)m], 6);
                if (r->sweep) {
                    row[k++] = ',';
                    k += fio_format_long(row + k, 24, ids[m]);
                }
                row[k++] = '\n';
                fio_text_put(&w->text, row, (size_t)k);
                continue;
            } else {
                char famtext[2] = { fc, '\0' };
                fio_text_char(&w->text, ' ');
                fio_text_long(&w->text, m + 1, 5);
                fio_text_char(&w->text, ' ');
                fio_text_pad(&w->text, l > 0 ? label : "-", 5);
                fio_text_char(&w->text, ' ');
                fio_text_pad(&w->text, famtext, 6);
                fio_text_char(&w->text, ' ');
                fio_text_f(&w->text, f, 14, 6);
                if (r->sweep) {
                    fio_text_puts(&w->text, "  ");
                    fio_text_long(&w->text, ids[m], 5);
                }
                if (f < 0) {
                    fio_text_puts(&w->text, "  unstable: growth rate ");
                    fio_text_f(&w->text, -f, 0, 6);
                }
            }
            fio_text_char(&w->text, '\n');
        }
    }
    if (prefix.failed) w->text.failed = 1;
    fio_text_free(&prefix);
}

/* Room in a share's map for local id l; 0 ok, -1 out of memory. */
static int map_room(freq_worker *w, int l)
{
    if (l < w->map_cap) return 0;
    int cap = 2 * l + 16, *m = realloc(w->map, (size_t)cap * sizeof *m);   /* rare: sized for the share */
    if (!m) return -1;
    memset(m + w->map_cap, 0, (size_t)(cap - w->map_cap) * sizeof *m);
    w->map = m;
    w->map_cap = cap;
    return 0;
}

/* The global id of local id `l` of a share through its map, a fresh one when first seen. */
static int global_id(freq_run *r, freq_worker *w, int l)
{
    if (map_room(w, l)) return -1;
    if (!w->map[l]) w->map[l] = ++r->next_id;
    return w->map[l];
}

/* `sweep`: the shares' ids into the sweep's. A share's first row is tracked once more from the
 * state at the end of the rows before it (the previous share's tracker and map), as one tracker
 * along the whole path would have: its modes take those ids, new ones the next free ids.
 * Tracking decides by shapes alone, so within a share the local ids are a renaming of the
 * global ones. */
static int join_shares(freq_run *r)
{
    const flex_tracker *prev = r->have_boundary ? r->boundary : NULL;
    const int *prev_map = r->boundary_map;
    int prev_cap = r->boundary_map_cap, rc = 0;
    flex_tracker *step = flex_tracker_new(flex_arm_ncoords(r->arm));
    if (!step) return -1;
    for (int t = 0; t < r->nblocks && !rc; t++) {
        freq_worker *w = &r->w[t];
        int lo, hi, ids[FLEX_MAX_COORDS];
        ident_share(r->n, r->nblocks, t, &lo, &hi);
        if (hi > r->limit) hi = r->limit;
        if (lo >= hi) break;
        memset(w->map, 0, (size_t)w->map_cap * sizeof *w->map);
        if (prev) {
            double th[FLEX_MAX_JOINTS];
            for (int j = 0; j < r->njoints; j++) th[j] = cli_rad(r->deg[(size_t)lo * (size_t)r->njoints + (size_t)j]);
            if (flex_tracker_copy(step, prev) || flex_ws_set_locks(r->ws, r->locks[lo] | r->base_locks)
                || flex_eval(r->ws, th, FLEX_WANT_SHAPES) || flex_tracker_step(step, r->ws, ids)
                || flex_nmodes(r->ws) != r->nm[lo]) { rc = -1; break; }
            const int *first = &r->track[(size_t)lo * (size_t)r->nmax];
            for (int m = 0; m < r->nm[lo]; m++) {
                int g = ids[m] < prev_cap && prev_map[ids[m]] ? prev_map[ids[m]] : ++r->next_id;
                if (map_room(w, first[m])) { rc = -1; break; }
                w->map[first[m]] = g;
            }
        }
        for (int i = lo; i < hi && !rc; i++)
            for (int m = 0; m < r->nm[i]; m++) {
                int *id = &r->track[(size_t)i * (size_t)r->nmax + (size_t)m];
                if ((*id = global_id(r, w, *id)) < 0) { rc = -1; break; }
            }
        prev = w->tracker;
        prev_map = w->map;
        prev_cap = w->map_cap;
        /* the last share reached: keep its state for the next chunk */
        if (hi == r->limit || t == r->nblocks - 1) {
            if (prev_cap > r->boundary_map_cap) {
                int *m = realloc(r->boundary_map, (size_t)prev_cap * sizeof *m);
                if (!m) { rc = -1; break; }
                r->boundary_map = m;
                r->boundary_map_cap = prev_cap;
            }
            memcpy(r->boundary_map, prev_map, (size_t)prev_cap * sizeof *prev_map);
            memset(r->boundary_map + prev_cap, 0, (size_t)(r->boundary_map_cap - prev_cap) * sizeof *prev_map);
            if (flex_tracker_copy(r->boundary, prev)) rc = -1;
            r->have_boundary = 1;
            prev_map = r->boundary_map;
            prev_cap = r->boundary_map_cap;
        }
    }
    flex_tracker_free(step);
    return rc;
}

/* Evaluate and print the chunk's rows. Returns EXIT_OK, or the status of the first failing
 * row after printing the rows before it (the message into err). */
static int run_chunk(freq_run *r, char *err, size_t errlen)
{
    r->nblocks = BLOCKS_PER_THREAD * r->threads;   /* no empty blocks */
    if (r->nblocks > MAX_BLOCKS) r->nblocks = MAX_BLOCKS;
    if (r->nblocks > r->n) r->nblocks = r->n > 0 ? r->n : 1;
    if (r->nblocks > r->max_nblocks) r->max_nblocks = r->nblocks;
    ident_run_blocks(r->threads, r->nblocks, evaluate_block, r);
    int rc = EXIT_OK;
    r->limit = r->n;
    for (int t = 0; t < r->nblocks; t++)
        if (r->w[t].fail_row >= 0) {
            r->limit = r->w[t].fail_row;
            rc = r->w[t].fail_status;
            snprintf(err, errlen, "%s", r->w[t].err);
            break;
        }
    if (r->sweep && join_shares(r)) {
        if (rc == EXIT_OK) snprintf(err, errlen, "mode tracking failed (out of memory?)");
        rc = EXIT_COMPUTE;
        r->limit = 0;
    }
    for (int i = 0; r->keep && i < r->limit; i++)
        for (int m = 0; m < r->nm[i]; m++)
            if (keep_mode(r, r->x[i], r->freq[(size_t)i * (size_t)r->nmax + (size_t)m] * r->unit,
                          r->track[(size_t)i * (size_t)r->nmax + (size_t)m], (char)r->fam[(size_t)i * (size_t)r->nmax + (size_t)m])) {
                snprintf(err, errlen, "out of memory");
                return EXIT_USAGE;
            }
    ident_run_blocks(r->threads, r->nblocks, format_block, r);
    for (int t = 0; t < r->nblocks; t++)
        if (emit(r, &r->w[t].text)) {
            snprintf(err, errlen, "writing the output failed");
            return EXIT_USAGE;
        }
    r->first += r->n;
    r->n = 0;
    r->ids.len = 0;
    return rc;
}

/* Add a row to the chunk. */
static void add_row(freq_run *r, const char *id, const double *deg, unsigned locks, double x)
{
    int i = r->n++;
    r->id_off[i] = (int)r->ids.len;
    fio_text_put(&r->ids, id, strlen(id) + 1);
    memcpy(&r->deg[(size_t)i * (size_t)r->njoints], deg, (size_t)r->njoints * sizeof *deg);
    r->locks[i] = locks;
    r->x[i] = x;
}

static int setup(freq_run *r)
{
    r->nmax = flex_arm_ncoords(r->arm);
    r->deg = malloc((size_t)CHUNK * (size_t)r->njoints * sizeof *r->deg);
    r->x = malloc(CHUNK * sizeof *r->x);
    r->freq = malloc((size_t)CHUNK * (size_t)r->nmax * sizeof *r->freq);
    r->tshare = malloc((size_t)CHUNK * (size_t)r->nmax * sizeof *r->tshare);
    r->fam = malloc((size_t)CHUNK * (size_t)r->nmax * sizeof *r->fam);
    r->track = calloc((size_t)CHUNK * (size_t)r->nmax, sizeof *r->track);
    if (!r->deg || !r->x || !r->freq || !r->tshare || !r->fam || !r->track) return -1;
    if (r->sweep && (!(r->ws = flex_ws_new(r->arm)) || !(r->boundary = flex_tracker_new(r->nmax)))) return -1;
    for (int t = 0; t < r->threads; t++) {
        if (!(r->wws[t] = flex_ws_new(r->arm))) return -1;
        if (r->sweep && !(r->wtracker[t] = flex_tracker_new(r->nmax))) return -1;
    }
    for (int b = 0; r->sweep && b < MAX_BLOCKS; b++) {   /* (untouched otherwise: no page faults) */
        freq_worker *w = &r->w[b];
        {
            w->map_cap = (CHUNK / MAX_BLOCKS + 2) * r->nmax + 1;   /* grows if a block needs more */
            if (!(w->tracker = flex_tracker_new(r->nmax)) || !(w->map = calloc((size_t)w->map_cap, sizeof *w->map)))
                return -1;
        }
    }
    return 0;
}

static void teardown(freq_run *r)
{
    for (int t = 0; t < IDENT_MAX_THREADS; t++) {
        flex_ws_free(r->wws[t]);
        flex_tracker_free(r->wtracker[t]);
    }
    for (int t = 0; t < (r->sweep ? MAX_BLOCKS : r->max_nblocks); t++) {   /* the blocks ever touched */
        flex_tracker_free(r->w[t].tracker);
        free(r->w[t].map);
        fio_text_free(&r->w[t].text);
    }
    free(r->deg);
    free(r->x);
    free(r->freq);
    free(r->tshare);
    free(r->fam);
    free(r->track);
    free(r->boundary_map);
    flex_tracker_free(r->boundary);
    flex_ws_free(r->ws);
    fio_text_free(&r->ids);
    free(r->kx);
    free(r->kf);
    free(r->kid);
    free(r->kfam);
}

/* --configs: read once and checked to the end, kept (row_store), then evaluated and printed in
 * chunks; a computation that fails prints the rows before it, then the failure. */
static int run_configs_file(freq_run *r)
{
    char err[FIO_ERRLEN], cerr[ERRLEN] = "";
    fio_configs *in;
    if (fio_configs_open_stream(r->o->configs, r->njoints, &in, err)) return cli_error("%s", err);
    row_store store = { .njoints = r->njoints };
    int rc = EXIT_OK, got;
    long nrows = 0;
    const char *id;
    double deg[FLEX_MAX_JOINTS];
    unsigned locks;
    while ((got = fio_configs_next(in, &id, deg, &locks, err)) == 1) {
        nrows++;
        if (store_add(&store, id, deg, locks)) { rc = cli_error("out of memory (or no room for a temporary file)"); break; }
    }
    if (rc == EXIT_OK && got < 0) rc = cli_error("%s", err);
    if (rc == EXIT_OK && nrows == 0) rc = cli_error("%s: no configurations (header only)",
                                                    strcmp(r->o->configs, "-") ? r->o->configs : "<stdin>");
    fio_configs_close(in);
    if (rc == EXIT_OK && store_rewind(&store)) rc = cli_error("the temporary copy of the configurations failed");
    fio_text t = { 0 };
    if (rc == EXIT_OK) {
        header(r, &t);
        if (emit(r, &t)) rc = cli_error("writing the output failed");
    }
    fio_text_free(&t);
    for (long row = 1; rc == EXIT_OK; row++) {
        int more = store_next(&store, &id, deg, &locks);
        if (more < 0) { rc = cli_error("the temporary copy of the configurations failed"); break; }
        if (more) add_row(r, id, deg, locks, (double)row);
        if ((r->n == CHUNK || (!more && r->n > 0)) && (rc = run_chunk(r, cerr, sizeof cerr))) rc = cli_fail(rc, "%s", cerr);
        if (!more) break;
    }
    store_free(&store);
    return rc;
}

typedef struct {
    const char *from, *to, *steps, *plot;
} path_args;

static int path_option(void *ctx, int id, const char *arg)
{
    path_args *a = ctx;
    char err[FIO_ERRLEN];
    switch (id) {
    case OPT_FROM: a->from = arg; return 0;
    case OPT_TO: a->to = arg; return 0;
    case OPT_STEPS: a->steps = arg; return 0;
    case OPT_PLOT:
        if (plot_check_path(arg, err, sizeof err)) return cli_error("--plot %s", err);
        a->plot = arg;
        return 0;
    }
    return EXIT_USAGE;
}

static int freq_main(int argc, char **argv, int path)
{
    static const struct option path_options[] = {
        { "from", required_argument, NULL, OPT_FROM },
        { "to", required_argument, NULL, OPT_TO },
        { "steps", required_argument, NULL, OPT_STEPS },
        { "plot", required_argument, NULL, OPT_PLOT },
        { NULL, 0, NULL, 0 }
    };
    const cli_command cmd = {
        path ? "sweep" : "freq", path ? sweep_usage : freq_usage,
        CO_ARM | CO_SET | CO_CONFIGS | CO_LOCK | CO_UNIT | CO_FORMAT | CO_THREADS | (path ? 0 : CO_AT),
        path ? path_options : NULL, path_option, 0, 0
    };
    cli_model_opts o;
    path_args sa = { 0 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &sa, &first);
    if (pr >= 0) return pr;
    const char *from = sa.from, *to = sa.to, *steps = sa.steps, *plot = sa.plot;
    char err[FIO_ERRLEN];
    if (path) {
        int ranged = from || to || steps;
        if (ranged && (!from || !to || !steps)) return cli_error("sweep: --from, --to and --steps go together");
        if (ranged == !!o.configs) return cli_error("sweep: give --configs FILE or --from/--to/--steps");
    } else if (!!o.at == !!o.configs) {
        return cli_error("freq: give exactly one of --at or --configs (see flexid freq --help)");
    }

    freq_run *r = calloc(1, sizeof *r);   /* large: the chunk's tables and the workers */
    if (!r) return cli_error("out of memory");
    r->o = &o;
    r->keep = plot != NULL;
    r->sweep = path;
    int rc = EXIT_OK;
    char xlabel[256] = "configuration (row of the --configs file)", title[512], locks[96], cerr[ERRLEN] = "";
    if (!(r->arm = cli_load_arm(&o))) { free(r); return EXIT_USAGE; }
    cli_outs *outs = cli_outs_new();
    cli_outs_model_inputs(outs, &o);
    cli_out *picture = cli_outs_add(outs, "--plot", plot, CLI_OUT_NAMED);
    if ((rc = cli_outs_open(outs))) goto done;
    r->njoints = flex_arm_njoints(r->arm);
    r->unit = cli_unit_factor(&o, r->arm);
    r->threads = o.at ? 1 : o.threads > 0 ? o.threads : ident_default_threads();
    if (o.lock && fio_parse_locks(o.lock, r->njoints, &r->base_locks, err, sizeof err)) {
        rc = cli_error("--lock %s", err);
        goto done;
    }
    fig_locks_words(r->base_locks, r->njoints, locks, sizeof locks);
    snprintf(title, sizeof title, "Natural frequencies along the rows of %s, %s (rows may lock more); labels: track ids",
             o.configs ? fig_basename(o.configs) : "", locks);
    if (setup(r)) { rc = cli_error("out of memory"); goto done; }

    double a[FLEX_MAX_JOINTS], b[FLEX_MAX_JOINTS];
    long n = 0;
    fio_text t = { 0 };
    if (o.at) {
        if (cli_parse_angles(o.at, r->njoints, a, err, sizeof err)) { rc = cli_error("--at %s", err); goto done; }
        header(r, &t);
        add_row(r, "at", a, 0, 1);
        if (emit(r, &t)) rc = cli_error("writing the output failed");
        else if ((rc = run_chunk(r, cerr, sizeof cerr))) rc = cli_fail(rc, "%s", cerr);
    } else if (o.configs) {
        rc = run_configs_file(r);
    } else {
        if ((rc = cli_parse_long("--steps", steps, 2, 1000000, &n))) goto done;
        if (cli_parse_angles(from, r->njoints, a, err, sizeof err)) { rc = cli_error("--from %s", err); goto done; }
        if (cli_parse_angles(to, r->njoints, b, err, sizeof err)) { rc = cli_error("--to %s", err); goto done; }
        header(r, &t);
        if (emit(r, &t)) { rc = cli_error("writing the output failed"); goto done; }
        /* against the angle that moves most (the others move with it, in proportion) */
        int moving = 0, nmoving = 0;
        for (int j = 0; j < r->njoints; j++) {
            nmoving += a[j] != b[j];
            if (fabs(b[j] - a[j]) > fabs(b[moving] - a[moving])) moving = j;
        }
        int len = snprintf(xlabel, sizeof xlabel, "theta%d [deg]", moving + 1);
        for (int j = 0, k = 0; j < r->njoints && nmoving > 1 && len < (int)sizeof xlabel; j++)
            if (j != moving && a[j] != b[j])
                len += snprintf(xlabel + len, sizeof xlabel - (size_t)len, "%s theta%d from %g to %g", k++ ? "," : "; with it",
                                j + 1, a[j], b[j]);
        char wa[160], wb[160];
        fig_angles_words(a, r->njoints, wa, sizeof wa);
        fig_angles_words(b, r->njoints, wb, sizeof wb);
        snprintf(title, sizeof title, "Natural frequencies from %s to %s, %s; modes tracked by shape, labels: track ids", wa,
                 wb, locks);
        for (long i = 0; i < n && rc == EXIT_OK; i++) {
            double deg[FLEX_MAX_JOINTS], s = (double)i / (double)(n - 1);
            char id[24];
            for (int j = 0; j < r->njoints; j++) deg[j] = a[j] + s * (b[j] - a[j]);
            snprintf(id, sizeof id, "%ld", i + 1);
            add_row(r, id, deg, 0, nmoving ? deg[moving] : (double)(i + 1));
            if ((r->n == CHUNK || i == n - 1) && (rc = run_chunk(r, cerr, sizeof cerr))) rc = cli_fail(rc, "%s", cerr);
        }
    }
    fio_text_free(&t);
    if (rc == EXIT_OK && r->ids.failed) rc = cli_error("out of memory");
    if (rc == EXIT_OK && picture && plot_path(r, picture, title, xlabel, err, sizeof err)) rc = cli_error("--plot %s", err);
    if (rc == EXIT_OK) rc = cli_outs_commit(outs);
done:
    cli_outs_free(outs);
    teardown(r);
    flex_arm_free(r->arm);
    free(r);
    return rc;
}

int cmd_freq(int argc, char **argv) { return freq_main(argc, argv, 0); }
int cmd_sweep(int argc, char **argv) { return freq_main(argc, argv, 1); }
