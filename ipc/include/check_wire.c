/* check_wire.c: checks deburr_wire.h against this compiler and against the golden byte dumps.
 *
 *   cc -std=c11 -Wall -Wextra -Werror -pedantic -I ipc/include ipc/include/check_wire.c -o check_wire
 *   ./check_wire ipc/golden/setpoint.txt ipc/golden/controller_feedback.txt
 *
 * (it is C++ too: c++ -std=c++17 -x c++ ...). It prints the layout this compiler gives each
 * struct of the header (`struct` and `field` lines), then decodes each golden dump into the
 * struct of its type name and prints the values (`decoded` lines), comparing them with the
 * dump's own `value` lines. Exit status 1 on any difference, with a `MISMATCH` line saying
 * which. It names no field itself: it walks the header's X-macro lists, so it never needs
 * editing when the layout changes. ipc/wire-gen's tests run it and compare its `field` lines
 * with the Rust compiler's offsets.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "deburr_wire.h"

#define MAX_BYTES 4096
#define MAX_LINES 256
#define MAX_LINE 1024

struct golden {
    char type[MAX_LINE];
    size_t size;
    unsigned char bytes[MAX_BYTES];
    size_t n_bytes;
    char values[MAX_LINES][MAX_LINE];
    size_t n_values;
};

static int failures = 0;

static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

static int read_golden(const char *path, struct golden *g) {
    FILE *f = fopen(path, "r");
    char line[MAX_LINE];
    memset(g, 0, sizeof *g);
    if (!f) {
        printf("MISMATCH cannot open %s\n", path);
        return 0;
    }
    while (fgets(line, sizeof line, f)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (strncmp(line, "type ", 5) == 0) {
            strncpy(g->type, line + 5, sizeof g->type - 1);
        } else if (strncmp(line, "size ", 5) == 0) {
            g->size = (size_t)strtoull(line + 5, NULL, 10);
        } else if (strncmp(line, "bytes ", 6) == 0) {
            const char *p = line + 6;
            while (p[0] && p[1] && g->n_bytes < MAX_BYTES) {
                int hi = hex_digit(p[0]), lo = hex_digit(p[1]);
                if (hi < 0 || lo < 0) {
                    printf("MISMATCH %s: bad hex in %s\n", path, line);
                    fclose(f);
                    return 0;
                }
                g->bytes[g->n_bytes++] = (unsigned char)(hi * 16 + lo);
                p += 2;
            }
        } else if (strncmp(line, "value ", 6) == 0 && g->n_values < MAX_LINES) {
            strncpy(g->values[g->n_values++], line + 6, MAX_LINE - 1);
        }
    }
    fclose(f);
    return 1;
}

/* The numbers after "FIELD " in the dump's value lines, or NULL. */
static const char *expected_values(const struct golden *g, const char *field) {
    size_t n = strlen(field);
    for (size_t i = 0; i < g->n_values; i++) {
        if (strncmp(g->values[i], field, n) == 0 && g->values[i][n] == ' ') {
            return g->values[i] + n + 1;
        }
    }
    return NULL;
}

static void check_U64(const char *rust, const char *field, const void *at, int count,
                      const struct golden *g) {
    const char *want = expected_values(g, field);
    printf("decoded %s %s", rust, field);
    for (int i = 0; i < count; i++) {
        uint64_t v;
        char *end = NULL;
        memcpy(&v, (const unsigned char *)at + (size_t)i * sizeof v, sizeof v);
        printf(" %" PRIu64, v);
        if (!want || strtoull(want, &end, 10) != v) failures++, want = NULL;
        else want = end;
    }
    printf("%s\n", want ? "" : "   <- MISMATCH with the dump's value line");
}

static void check_U32(const char *rust, const char *field, const void *at, int count,
                      const struct golden *g) {
    const char *want = expected_values(g, field);
    printf("decoded %s %s", rust, field);
    for (int i = 0; i < count; i++) {
        uint32_t v;
        char *end = NULL;
        memcpy(&v, (const unsigned char *)at + (size_t)i * sizeof v, sizeof v);
        printf(" %" PRIu32, v);
        if (!want || strtoull(want, &end, 10) != v) failures++, want = NULL;
        else want = end;
    }
    printf("%s\n", want ? "" : "   <- MISMATCH with the dump's value line");
}

static void check_F64(const char *rust, const char *field, const void *at, int count,
                      const struct golden *g) {
    const char *want = expected_values(g, field);
    printf("decoded %s %s", rust, field);
    for (int i = 0; i < count; i++) {
        double v;
        char *end = NULL;
        memcpy(&v, (const unsigned char *)at + (size_t)i * sizeof v, sizeof v);
        printf(" %.17g", v);
        if (!want || strtod(want, &end) != v) failures++, want = NULL;
        else want = end;
    }
    printf("%s\n", want ? "" : "   <- MISMATCH with the dump's value line");
}

#define PRINT_FIELD(T, RUST, FIELD, KIND, COUNT)                                              \
    printf("field %s %s offset %zu size %zu count %d\n", #RUST, #FIELD, (size_t)offsetof(T, FIELD), \
           sizeof(((T *)0)->FIELD), COUNT);

#define PRINT_STRUCT(T, RUST, FIELDS, TYPE_NAME)                                                 \
    printf("struct %s size %zu align %zu type %s\n", #RUST, sizeof(T), (size_t)DEBURR_ALIGNOF(T), \
           TYPE_NAME);                                                                           \
    FIELDS(PRINT_FIELD)

#define CHECK_FIELD(T, RUST, FIELD, KIND, COUNT) \
    check_##KIND(#RUST, #FIELD, (const unsigned char *)&value + offsetof(T, FIELD), COUNT, g);

#define DECODE_STRUCT(T, RUST, FIELDS, TYPE_NAME)                                           \
    if (strcmp(g->type, TYPE_NAME) == 0) {                                                  \
        T value;                                                                            \
        matched = 1;                                                                        \
        if (g->size != sizeof(T) || g->n_bytes != sizeof(T)) {                              \
            printf("MISMATCH %s: %zu bytes (size %zu) in the dump, sizeof(%s) is %zu\n", path, \
                   g->n_bytes, g->size, #T, sizeof(T));                                     \
            failures++;                                                                     \
        } else {                                                                            \
            memcpy(&value, g->bytes, sizeof(T));                                            \
            FIELDS(CHECK_FIELD)                                                             \
        }                                                                                   \
    }

static struct golden golden_buffer;

int main(int argc, char **argv) {
    DEBURR_WIRE_STRUCTS(PRINT_STRUCT)
    for (int a = 1; a < argc; a++) {
        const char *path = argv[a];
        struct golden *g = &golden_buffer;
        int matched = 0;
        if (!read_golden(path, g)) {
            failures++;
            continue;
        }
        DEBURR_WIRE_STRUCTS(DECODE_STRUCT)
        if (!matched) {
            printf("MISMATCH %s: type \"%s\" is not in deburr_wire.h\n", path, g->type);
            failures++;
        }
    }
    if (failures) {
        printf("MISMATCH %d value(s) differ\n", failures);
        return 1;
    }
    printf("ok\n");
    return 0;
}
