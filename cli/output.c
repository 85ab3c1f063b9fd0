/* output.c: atomic output files (write a temporary next to the target, then rename). */
#include "output.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int cli_out_open(cli_out *o, const char *path, char *err, size_t errlen)
{
    memset(o, 0, sizeof *o);
    if (strlen(path) + 16 >= sizeof o->tmp) { snprintf(err, errlen, "%s: path too long", path); return -1; }
    snprintf(o->path, sizeof o->path, "%s", path);
    snprintf(o->tmp, sizeof o->tmp, "%s.tmpXXXXXX", path);
    int fd = mkstemp(o->tmp);
    if (fd < 0) { snprintf(err, errlen, "%s: cannot write there: %s", path, strerror(errno)); return -1; }
    mode_t mask = umask(0);   /* mkstemp makes 0600: give the file the mode a plain open would */
    umask(mask);
    fchmod(fd, 0666 & ~mask);
    o->fp = fdopen(fd, "w");
    if (!o->fp) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        close(fd);
        unlink(o->tmp);
        return -1;
    }
    return 0;
}

int cli_out_commit(cli_out *o, char *err, size_t errlen)
{
    /* on disk before the rename, so that a crash leaves the old file or the whole new one */
    int bad = ferror(o->fp) || fflush(o->fp) != 0 || fsync(fileno(o->fp)) != 0;
    int saved = errno;
    if (fclose(o->fp) != 0 && !bad) { bad = 1; saved = errno; }
    o->fp = NULL;
    if (!bad && rename(o->tmp, o->path) != 0) { bad = 1; saved = errno; }
    if (bad) {
        snprintf(err, errlen, "%s: writing failed: %s", o->path, strerror(saved));
        unlink(o->tmp);
    }
    o->tmp[0] = '\0';
    return bad ? -1 : 0;
}

void cli_out_abort(cli_out *o)
{
    if (o->fp) fclose(o->fp);
    o->fp = NULL;
    if (o->tmp[0]) unlink(o->tmp);
    o->tmp[0] = '\0';
}
