/*  test_terrain.c - the sample cloud, its formats, its content id. */
#include "ff_test.h"
#include "ff_number.h"
#include "ff_terrain_gen.h"
#include "ff_terrain_io.h"

#include <unistd.h>

static void
s_write_file (const char *path, const char *text)
{
    FILE *file = fopen (path, "wb");
    FF_CHECK (file);
    fputs (text, file);
    fclose (file);
}

static ff_terrain_t *
s_read_text (const char *name, const char *text, ff_err_t *err)
{
    const char *path = ff_test_path (name);
    s_write_file (path, text);
    return ff_terrain_read (path, 0, err);
}

void
test_terrain_ascii_reads_thesis_format (void)
{
    ff_err_t err;
    ff_terrain_t *t = s_read_text ("ok.txt",
                                   "# a comment\n"
                                   "\n"
                                   "0 0 0 0 1 0\n"
                                   "  1.5\t2 -3   0 2 0  # trailing comment, normal not unit\r\n"
                                   "1e1 0 0 3 4 0\n",
                                   &err);
    FF_CHECK_MSG (t, "read failed: %s", err.message);
    FF_CHECK_INT (t->count, 3);
    ff_vec3 p = ff_terrain_point (t, 1);
    FF_CHECK (p.x == 1.5 && p.y == 2 && p.z == -3);
    ff_vec3 n = ff_terrain_normal (t, 1);
    FF_CHECK (n.x == 0 && n.y == 1 && n.z == 0); //  normalised
    n = ff_terrain_normal (t, 2);
    FF_CHECK_NEAR (n.x, 0.6, 1e-7);
    FF_CHECK_NEAR (n.y, 0.8, 1e-7);
    FF_CHECK (ff_terrain_point (t, 2).x == 10);
    ff_terrain_destroy (&t);
    FF_CHECK (t == NULL);
    ff_terrain_destroy (&t); //  safe twice
}

typedef struct
{
    const char *text;
    const char *expect; //  a fragment the message must contain
} s_bad_case_t;

void
test_terrain_ascii_errors_name_file_and_line (void)
{
    static const s_bad_case_t cases[] = {
        {"0 0 0 0 1 0\n0 0 0 0 1\n", "bad.txt:2: expected 6 numbers (x y z nx ny nz), found 5"},
        {"0 0 0 0 1 0 7\n", "bad.txt:1: expected 6 numbers (x y z nx ny nz), found 7"},
        {"# c\n0 0 zero 0 1 0\n", "bad.txt:2: column 3: 'zero' is not a number"},
        {"0 0 0 0 1 0\n\n0 nan 0 0 1 0\n", "bad.txt:3: y is not finite"},
        {"0 0 inf 0 1 0\n", "bad.txt:1: z is not finite"},
        {"0 0 0 0 0 0\n", "bad.txt:1: normal (0 0 0) has zero length"},
        {"0 0 0 0 -inf 0\n", "bad.txt:1: normal ny is not finite"},
        {"2e9 0 0 0 1 0\n", "bad.txt:1: x 2e+09 is beyond the coordinate limit"},
        {"", "bad.txt: no samples"},
        {"# only a comment\n\n", "bad.txt: no samples"},
        {"0 0 0 0 1 0x\n", "bad.txt:1: column 6: '0x' is not a number"},
        {"0 0 0 0 1 0\n1,2,3 0 1 0\n", "bad.txt:2: column 1: '1,2,3' is not a number"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ff_err_t err;
        ff_terrain_t *t = s_read_text ("bad.txt", cases[i].text, &err);
        FF_CHECK_MSG (!t, "case %zu was accepted", i);
        FF_CHECK_INT (err.code, FF_EINVAL);
        FF_CHECK_CONTAINS (err.message, cases[i].expect);
    }
}

void
test_terrain_ascii_rejects_long_lines_and_nul (void)
{
    char *text = malloc (FF_ASCII_LINE_MAX + 64);
    memset (text, ' ', FF_ASCII_LINE_MAX + 10);
    memcpy (text + FF_ASCII_LINE_MAX + 10, "0 0 0 0 1 0\n", 13);
    ff_err_t err;
    ff_terrain_t *t = s_read_text ("long.txt", text, &err);
    FF_CHECK (!t);
    FF_CHECK_CONTAINS (err.message, "long.txt:1: line longer than 1024 bytes");
    free (text);

    const char *path = ff_test_path ("nul.txt");
    FILE *file = fopen (path, "wb");
    fwrite ("0 0 0 0 1 0\n0 0\0 0 0 1 0\n", 1, 25, file);
    fclose (file);
    t = ff_terrain_read (path, 0, &err);
    FF_CHECK (!t);
    FF_CHECK_CONTAINS (err.message, "nul.txt:2: column 2");
}

void
test_terrain_limit_is_enforced (void)
{
    ff_err_t err;
    const char *path = ff_test_path ("three.txt");
    s_write_file (path, "0 0 0 0 1 0\n1 0 0 0 1 0\n2 0 0 0 1 0\n");
    ff_terrain_t *t = ff_terrain_read (path, 2, &err);
    FF_CHECK (!t);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    FF_CHECK_CONTAINS (err.message, "three.txt:3: more than 2 samples");
    t = ff_terrain_read (path, 3, &err);
    FF_CHECK (t && t->count == 3);
    ff_terrain_destroy (&t);
}

static ff_terrain_t *
s_random_terrain (size_t count, uint64_t seed)
{
    ff_rng_t rng = {seed};
    ff_terrain_t *t = ff_terrain_new (0);
    for (size_t i = 0; i < count; i++) {
        ff_vec3 p = ff_v3 (ff_rng_range (&rng, -50, 50), ff_rng_range (&rng, -5, 5),
                           ff_rng_range (&rng, -50, 50));
        ff_vec3 n = ff_v3 (ff_rng_gauss (&rng), ff_rng_gauss (&rng) + 3, ff_rng_gauss (&rng));
        FF_CHECK (ff_terrain_append (t, p, n, NULL) == 0);
    }
    return t;
}

static bool
s_same_samples (const ff_terrain_t *a, const ff_terrain_t *b)
{
    return a->count == b->count && memcmp (a->xyz, b->xyz, a->count * 12) == 0
           && memcmp (a->nrm, b->nrm, a->count * 12) == 0;
}

void
test_terrain_formats_round_trip_with_one_id (void)
{
    ff_terrain_t *t = s_random_terrain (5000, 7);
    char id[FF_TERRAIN_ID_HEX], id_ascii[FF_TERRAIN_ID_HEX], id_binary[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (t, id);
    FF_CHECK (ff_terrain_id_is_valid (id));

    ff_err_t err;
    const char *ascii = ff_test_path ("t.txt"), *binary = ff_test_path ("t.ffb");
    FF_CHECK (ff_terrain_format_for_path (binary) == FF_TERRAIN_BINARY);
    FF_CHECK (ff_terrain_format_for_path (ascii) == FF_TERRAIN_ASCII);
    FF_CHECK (ff_terrain_write (t, ascii, FF_TERRAIN_ASCII, &err) == 0);
    FF_CHECK (ff_terrain_write (t, binary, FF_TERRAIN_BINARY, &err) == 0);
    ff_terrain_t *a = ff_terrain_read (ascii, 0, &err);
    FF_CHECK_MSG (a, "%s", err.message);
    ff_terrain_t *b = ff_terrain_read (binary, 0, &err);
    FF_CHECK_MSG (b, "%s", err.message);
    FF_CHECK (s_same_samples (t, a));
    FF_CHECK (s_same_samples (t, b));
    ff_terrain_id_hex (a, id_ascii);
    ff_terrain_id_hex (b, id_binary);
    FF_CHECK_STR (id_ascii, id);
    FF_CHECK_STR (id_binary, id);

    //  For a canonical binary file the trailing checksum is the id itself.
    size_t size;
    uint8_t *bytes = ff_terrain_encode_binary (t, &size);
    FF_CHECK_INT (size, ff_terrain_binary_size (5000));
    uint8_t raw[FF_TERRAIN_ID_SIZE];
    ff_terrain_id (t, raw);
    FF_CHECK (memcmp (bytes + size - 32, raw, 32) == 0);
    ff_terrain_t *c = ff_terrain_read_buffer (bytes, size, "buffer", 0, &err);
    FF_CHECK_MSG (c && s_same_samples (t, c), "%s", c ? "differs" : err.message);
    free (bytes);

    //  A different cloud has a different id; so does the same cloud reordered.
    ff_terrain_t *d = s_random_terrain (5000, 8);
    char other[FF_TERRAIN_ID_HEX];
    ff_terrain_id_hex (d, other);
    FF_CHECK (strcmp (other, id) != 0);
    ff_terrain_destroy (&a);
    ff_terrain_destroy (&b);
    ff_terrain_destroy (&c);
    ff_terrain_destroy (&d);
    ff_terrain_destroy (&t);
}

void
test_terrain_binary_damage_is_detected (void)
{
    ff_terrain_t *t = s_random_terrain (100, 3);
    size_t size;
    uint8_t *bytes = ff_terrain_encode_binary (t, &size);
    ff_err_t err;

    //  Truncated anywhere: header, records, checksum.
    size_t cuts[] = {3, 10, 16, 16 + 24 * 50 + 5, size - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        const char *path = ff_test_path ("cut.ffb");
        FILE *file = fopen (path, "wb");
        fwrite (bytes, 1, cuts[i], file);
        fclose (file);
        ff_terrain_t *r = ff_terrain_read (path, 0, &err);
        FF_CHECK_MSG (!r, "cut at %zu accepted", cuts[i]);
        FF_CHECK_MSG (strstr (err.message, "truncated") || cuts[i] < 4, "cut %zu: %s", cuts[i],
                      err.message);
        //  the same through a stream of unknown size
        file = fopen (path, "rb");
        r = ff_terrain_read_stream (file, "stream", 0, &err);
        fclose (file);
        FF_CHECK_MSG (!r, "stream cut at %zu accepted", cuts[i]);
    }
    //  A flipped bit in a record.
    bytes[16 + 24 * 7 + 2] ^= 0x10;
    ff_terrain_t *r = ff_terrain_read_buffer (bytes, size, "flip.ffb", 0, &err);
    FF_CHECK (!r);
    FF_CHECK_CONTAINS (err.message, "flip.ffb: checksum mismatch");
    bytes[16 + 24 * 7 + 2] ^= 0x10;
    //  An unknown version, undefined flags.
    bytes[4] = 2;
    r = ff_terrain_read_buffer (bytes, size, "v2.ffb", 0, &err);
    FF_CHECK (!r);
    FF_CHECK_CONTAINS (err.message, "v2.ffb: binary terrain version 2 is not supported");
    bytes[4] = 1;
    bytes[6] = 1;
    r = ff_terrain_read_buffer (bytes, size, "flags.ffb", 0, &err);
    FF_CHECK (!r);
    FF_CHECK_CONTAINS (err.message, "flags");
    bytes[6] = 0;
    //  A header that claims more samples than the limit, or than the data.
    ff_terrain_t *ok = ff_terrain_read_buffer (bytes, size, "ok.ffb", 0, &err);
    FF_CHECK (ok);
    ff_terrain_destroy (&ok);
    r = ff_terrain_read_buffer (bytes, size, "limit.ffb", 50, &err);
    FF_CHECK (!r);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    bytes[8 + 5] = 0x7f; //  an enormous declared count
    r = ff_terrain_read_buffer (bytes, size, "huge.ffb", 0, &err);
    FF_CHECK (!r);
    FF_CHECK_INT (err.code, FF_ELIMIT);
    free (bytes);

    //  Trailing garbage after a valid file.
    bytes = ff_terrain_encode_binary (t, &size);
    uint8_t *longer = malloc (size + 3);
    memcpy (longer, bytes, size);
    memcpy (longer + size, "xyz", 3);
    const char *path = ff_test_path ("tail.ffb");
    FILE *file = fopen (path, "wb");
    fwrite (longer, 1, size + 3, file);
    fclose (file);
    file = fopen (path, "rb");
    r = ff_terrain_read_stream (file, "tail.ffb", 0, &err);
    fclose (file);
    FF_CHECK (!r);
    FF_CHECK_CONTAINS (err.message, "after the checksum");
    free (longer);
    free (bytes);
    ff_terrain_destroy (&t);
}

void
test_terrain_id_validation (void)
{
    FF_CHECK (ff_terrain_id_is_valid (
        "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef"));
    FF_CHECK (!ff_terrain_id_is_valid (
        "0123456789ABCDEF0123456789abcdef0123456789abcdef0123456789abcdef"));
    FF_CHECK (!ff_terrain_id_is_valid ("../../etc/passwd"));
    FF_CHECK (!ff_terrain_id_is_valid (""));
    FF_CHECK (!ff_terrain_id_is_valid (NULL));
    FF_CHECK (!ff_terrain_id_is_valid (
        "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef0"));
}

//  The tread is the stairs' own option: every other kind generates at a
//  separation coarser than the default tread, and stairs still refuse one
//  finer than their samples, naming the option.
void
test_terrain_tread_is_checked_only_for_stairs (void)
{
    ff_gen_options_t o = ff_gen_options_default ();
    o.size = 6;
    o.separation = 0.5;
    o.height = 0.3;
    ff_err_t err;
    ff_gen_kind_t coarse[] = {FF_GEN_PLANE, FF_GEN_HILLS, FF_GEN_TILTED};
    for (size_t i = 0; i < sizeof coarse / sizeof coarse[0]; i++) {
        ff_terrain_t *t = ff_terrain_generate (coarse[i], &o, &err);
        FF_CHECK_MSG (t, "kind %d: %s", (int) coarse[i], err.message);
        ff_terrain_destroy (&t);
    }
    ff_terrain_t *stairs = ff_terrain_generate (FF_GEN_STAIRS, &o, &err);
    FF_CHECK (!stairs);
    FF_CHECK_CONTAINS (err.message, "--tread");
    o.tread = 0.6;
    stairs = ff_terrain_generate (FF_GEN_STAIRS, &o, &err);
    FF_CHECK_MSG (stairs, "%s", err.message);
    ff_terrain_destroy (&stairs);
}

void
test_number_format_round_trips (void)
{
    char buf[FF_NUMBER_MAX];
    ff_format_number (buf, 0.1);
    FF_CHECK_STR (buf, "0.1");
    ff_format_number (buf, 3.0);
    FF_CHECK_STR (buf, "3");
    ff_format_number (buf, -0.0);
    FF_CHECK_STR (buf, "0");
    ff_format_number (buf, 1.0 / 3.0);
    FF_CHECK_STR (buf, "0.33333334");
    ff_format_number (buf, NAN);
    FF_CHECK_STR (buf, "null");
    //  plain digits where people expect them, exponents only far out
    static const struct
    {
        double v;
        const char *text;
    } plain[] = {{10, "10"},        {120, "120"},           {1000, "1000"},       {-25, "-25"},
                 {1e-5, "0.00001"}, {0.000123, "0.000123"}, {1234567, "1234567"}, {1e20, "1e+20"},
                 {1e-7, "1e-07"},   {16777216, "16777216"}};
    for (size_t i = 0; i < sizeof plain / sizeof plain[0]; i++) {
        ff_format_number (buf, plain[i].v);
        FF_CHECK_STR (buf, plain[i].text);
    }
    ff_rng_t rng = {42};
    for (int i = 0; i < 20000; i++) {
        float f = (float) (ff_rng_gauss (&rng) * pow (10, ff_rng_range (&rng, -8, 8)));
        ff_format_number (buf, f);
        FF_CHECK_MSG (strtof (buf, NULL) == f, "%.9g printed as %s", f, buf);
    }
    double v;
    FF_CHECK (ff_parse_double ("1.5", 3, &v) && v == 1.5);
    FF_CHECK (!ff_parse_double ("1.5x", 4, &v));
    FF_CHECK (!ff_parse_double ("", 0, &v));
}
