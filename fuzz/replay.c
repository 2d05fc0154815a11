/* SPDX-License-Identifier: GPL-3.0-or-later */
/* Runs a fuzz target over every file of the given directories, without
 * libFuzzer: the checked-in corpus becomes a regression test in every build
 * (with gcc's sanitizers in the sanitized one). */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int main(int argc, char **argv)
{
    int i, files = 0;
    for (i = 1; i < argc; i++) {
        DIR *dir = opendir(argv[i]);
        struct dirent *e;
        if (dir == NULL) {
            fprintf(stderr, "replay: cannot open %s\n", argv[i]);
            return 1;
        }
        while ((e = readdir(dir)) != NULL) {
            char path[4096];
            FILE *f;
            unsigned char *buffer;
            long size;
            if (e->d_name[0] == '.')
                continue;
            snprintf(path, sizeof path, "%s/%s", argv[i], e->d_name);
            f = fopen(path, "rb");
            if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0) {
                fprintf(stderr, "replay: cannot read %s\n", path);
                return 1;
            }
            rewind(f);
            buffer = malloc((size_t)size + 1);
            if (buffer == NULL || fread(buffer, 1, (size_t)size, f) != (size_t)size) {
                fprintf(stderr, "replay: cannot read %s\n", path);
                return 1;
            }
            fclose(f);
            LLVMFuzzerTestOneInput(buffer, (size_t)size);
            free(buffer);
            files++;
        }
        closedir(dir);
    }
    printf("replay: %d inputs, none crashed\n", files);
    return files > 0 ? 0 : 1;
}
