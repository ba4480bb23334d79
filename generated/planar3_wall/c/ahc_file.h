// copied verbatim by ahcgen from ahcgen/package_runtime/c/ahc_file.h into every generated package; do not edit
/* Opening table.bin: a regular file only.  Included first by <name>_table.c (it selects
 * POSIX before any system header is read).  fopen of a FIFO blocks until a writer appears
 * and a device may read without end, so on POSIX systems the file is opened without
 * blocking and refused unless fstat says it is a regular file; elsewhere plain fopen.
 * A static function in a header, like ahc_sincos.h: no symbol, no clash between packages. */
#ifndef AHC_FILE_H
#define AHC_FILE_H

#if defined(__unix__) || defined(__APPLE__)
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200112L /* open, fstat, fdopen under -std=c99 */
#endif
#define AHC_FILE_POSIX 1
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif
#include <stdio.h>

/* fopen(path, "rb") of a regular file, else NULL (a FIFO or a device refused at once) */
static FILE *ahc_open_regular(const char *path)
{
#ifdef AHC_FILE_POSIX
    struct stat st;
    FILE *f;
    int fd = open(path, O_RDONLY | O_NONBLOCK);
    if (fd < 0) return NULL;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        return NULL;
    }
    f = fdopen(fd, "rb");
    if (f == NULL) close(fd);
    return f;
#else
    return fopen(path, "rb");
#endif
}

#endif /* AHC_FILE_H */
