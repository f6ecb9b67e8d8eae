/*
 * The resource location the loader shim hands pythonfmu (see shim.c).  pythonfmu 0.7.0
 * strips a literal "file://" and replaces every "%20" by a space (PySlaveInstance.cpp,
 * CppfmuInstantiateSlave), and a folder without its slavemodule.txt crashes the host;
 * so the shim decodes any form of file URI itself, checks the folder, and names a
 * folder pythonfmu cannot read back by a descriptor it holds open on it.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "instance.h"

/* The folder a file URI (any of its forms, %XX decoded) or a plain path names;
 * NULL for anything else.  Free it. */
static char *resource_folder(const char *uri)
{
    const char *path;
    char *out;
    size_t j = 0;
    if (uri == NULL)
        return NULL;
    if (strncmp(uri, "file://localhost/", 17) == 0)
        path = uri + 16;
    else if (strncmp(uri, "file:///", 8) == 0)
        path = uri + 7;
    else if (strncmp(uri, "file:/", 6) == 0 && uri[6] != '/')
        path = uri + 5;
    else if (uri[0] == '/')
        return strdup(uri); /* not a URI, but some hosts pass the path itself */
    else
        return NULL;
    out = malloc(strlen(path) + 1);
    if (out == NULL)
        return NULL;
    for (size_t i = 0; path[i] != '\0'; i++) {
        unsigned int byte;
        if (path[i] == '%' && isxdigit((unsigned char)path[i + 1]) && isxdigit((unsigned char)path[i + 2]) &&
            sscanf(path + i + 1, "%2x", &byte) == 1) {
            out[j++] = (char)byte;
            i += 2;
        } else {
            out[j++] = path[i];
        }
    }
    out[j] = '\0';
    return out;
}

/* 1 if text is valid UTF-8 (pythonfmu hands such strings to PyUnicode_FromString). */
int is_utf8(const char *text)
{
    const unsigned char *s = (const unsigned char *)text;
    while (*s) {
        size_t extra = *s < 0x80 ? 0 : (*s >> 5) == 0x6 ? 1 : (*s >> 4) == 0xE ? 2 : (*s >> 3) == 0x1E ? 3 : 9;
        if (extra == 9 || (extra == 1 && *s < 0xC2))
            return 0;
        for (size_t k = 1; k <= extra; k++)
            if ((s[k] & 0xC0) != 0x80)
                return 0;
        s += extra + 1;
    }
    return 1;
}

/* 1 if pythonfmu reads the folder back as written: no "%20" (it would become a space)
 * and ASCII only (an interpreter embedded in a host with the C locale decodes file
 * names as ASCII, and cannot import from a non-ASCII folder). */
static int pythonfmu_reads_back(const char *folder)
{
    if (strstr(folder, "%20") != NULL)
        return 0;
    for (const unsigned char *s = (const unsigned char *)folder; *s; s++)
        if (*s >= 0x80)
            return 0;
    return 1;
}

char *pythonfmu_location(const char *uri, int *folder_fd, char *problem, size_t size)
{
    char *folder = resource_folder(uri);
    char *location, *marker;
    *folder_fd = -1;
    if (folder == NULL) {
        snprintf(problem, size, "fmuResourceLocation %s is not a file URI of the FMU's resources folder",
                 uri ? uri : "(none)");
        return NULL;
    }
    marker = malloc(strlen(folder) + sizeof "/slavemodule.txt");
    location = malloc(strlen(folder) + sizeof "file:///proc/self/fd/2147483647");
    if (marker == NULL || location == NULL) {
        snprintf(problem, size, "out of memory");
        free(folder), free(marker), free(location);
        return NULL;
    }
    sprintf(marker, "%s/slavemodule.txt", folder);
    if (access(marker, R_OK) != 0) {
        snprintf(problem, size, "fmuResourceLocation %s: %s is not this FMU's resources folder (no slavemodule.txt)",
                 uri, folder);
        free(location);
        location = NULL;
    } else if (!pythonfmu_reads_back(folder)) {
        *folder_fd = open(folder, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
        if (*folder_fd < 0) {
            snprintf(problem, size, "fmuResourceLocation %s: cannot open the folder %s", uri, folder);
            free(location);
            location = NULL;
        } else {
            sprintf(location, "file:///proc/self/fd/%d", *folder_fd);
        }
    } else {
        sprintf(location, "file://%s", folder);
    }
    free(folder);
    free(marker);
    return location;
}
