/*
 * main() for the fuzz harness without libFuzzer: runs LLVMFuzzerTestOneInput on
 * every file named on the command line (the regression inputs, a corpus), so
 * the same inputs run under gcc's sanitizers or valgrind. Exit 0 if all pass;
 * a failing property aborts.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replayed(const char *path)
{
    FILE *file = fopen(path, "rb");
    uint8_t *data;
    long size;
    if (file == NULL || fseek(file, 0, SEEK_END) != 0 || (size = ftell(file)) < 0 || fseek(file, 0, SEEK_SET) != 0) {
        fprintf(stderr, "%s: cannot read\n", path);
        return 0;
    }
    data = malloc((size_t)size + 1u);
    if (data == NULL || fread(data, 1, (size_t)size, file) != (size_t)size) {
        fprintf(stderr, "%s: cannot read\n", path);
        return 0;
    }
    fclose(file);
    LLVMFuzzerTestOneInput(data, (size_t)size);
    free(data);
    return 1;
}

int main(int argc, char **argv)
{
    int i, ok = 1;
    for (i = 1; i < argc; ++i) {
        ok &= replayed(argv[i]);
    }
    printf("replayed %d input(s)\n", argc - 1);
    return ok ? 0 : 1;
}
