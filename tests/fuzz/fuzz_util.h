/* fuzz_util.h: helpers for the fuzz targets: the readers take paths, so each input goes to a
 * per-process file first. */
#ifndef FUZZ_UTIL_H
#define FUZZ_UTIL_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

static char fuzz_path[128];

static inline void fuzz_remove_file(void) { unlink(fuzz_path); }

/* Write data to this process's scratch file and return its path (static storage); the file
 * is removed when the process exits. */
static inline const char *fuzz_file(const uint8_t *data, size_t size, const char *ext)
{
    char *path = fuzz_path;
    if (!path[0]) atexit(fuzz_remove_file);
    snprintf(fuzz_path, sizeof fuzz_path, "%s/flexid-fuzz-%ld%s", getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp",
             (long)getpid(), ext);
    FILE *fp = fopen(path, "wb");
    if (!fp) abort();
    if (size && fwrite(data, 1, size, fp) != size) abort();
    fclose(fp);
    return path;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
