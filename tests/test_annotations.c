/* Annotations: imglab XML written and read back, the real-rubik JSON, dlib's own layout, the
 * JSON reader on its own, and hostile input of every kind. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "json.h"
#include "partfit.h"

#define SEEDS "tests/fuzz/seeds/annotations/"

static enum pf_status load_text(const char *text, pf_annotations **out)
{
    return pf_annotations_load_buffer(text, strlen(text), out);
}

/* Loading must fail with the status, leaving *out NULL (LeakSanitizer checks the rest). */
static void expect_failure(const char *text, enum pf_status expected)
{
    pf_annotations *a = (pf_annotations *)&a; /* not NULL, so the reset is seen */
    enum pf_status got = load_text(text, &a);
    if (got != expected)
        fail_msg("expected status %d, got %d, for: %s", expected, got, text);
    assert_null(a);
}

static pf_object_annotation cube_object(double x0, double y0)
{
    pf_object_annotation o;
    memset(&o, 0, sizeof o);
    strcpy(o.label, "cube");
    o.n_parts = 7;
    for (size_t i = 0; i < 7; i++) {
        o.parts[i][0] = x0 + 10.125 * (double)i + 1.0 / 3.0;
        o.parts[i][1] = y0 - 7.3 * (double)i;
        o.visible[i] = 1;
    }
    o.box[0] = x0 - 5;
    o.box[1] = y0 - 50.5;
    o.box[2] = 80.25;
    o.box[3] = 60;
    return o;
}

/* A set with the awkward cases: special characters, UTF-8, hidden parts (last one too), an
 * ignore box, a box with neither label nor parts, an image without size or objects. */
static pf_annotations *sample_set(void)
{
    pf_annotations *a;
    size_t index;
    assert_int_equal(pf_annotations_new(&a), PF_OK);
    assert_int_equal(pf_annotations_add_image(a, "scene 0 & <1> 'q' \"d\".png", 640, 480,
                                              "cube", &index), PF_OK);
    assert_int_equal(index, 0);
    pf_object_annotation o = cube_object(100, 200);
    o.visible[2] = 0;
    o.parts[2][0] = o.parts[2][1] = 0; /* a hidden part has no position in imglab */
    o.visible[6] = 0;
    o.parts[6][0] = o.parts[6][1] = 0;
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_OK);
    o = cube_object(-3.5, 1e-3);
    strcpy(o.label, "a&b<c>");
    o.ignore = 1;
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_OK);
    pf_object_annotation bare;
    memset(&bare, 0, sizeof bare);
    bare.box[0] = 1, bare.box[1] = 2, bare.box[2] = 3, bare.box[3] = 4;
    assert_int_equal(pf_annotations_add_object(a, 0, &bare), PF_OK);
    assert_int_equal(pf_annotations_add_image(a, "caf\xc3\xa9/\xe2\x82\xac.jpg", 0, 0, NULL, &index),
                     PF_OK);
    assert_int_equal(index, 1);
    assert_int_equal(pf_annotations_add_image(a, "tab\there.png", 10, 20, "impossible", NULL),
                     PF_OK);
    o = cube_object(12345.678901234567, 0.1);
    strcpy(o.label, "impossible");
    assert_int_equal(pf_annotations_add_object(a, 2, &o), PF_OK);
    return a;
}

static void assert_same_object(const pf_object_annotation *x, const pf_object_annotation *y,
                               double tolerance)
{
    assert_string_equal(x->label, y->label);
    assert_int_equal(x->n_parts, y->n_parts);
    assert_int_equal(x->ignore, y->ignore);
    for (int k = 0; k < 4; k++)
        assert_true(fabs(x->box[k] - y->box[k]) <= tolerance);
    for (size_t i = 0; i < x->n_parts; i++) {
        assert_int_equal(x->visible[i], y->visible[i]);
        if (x->visible[i]) {
            assert_true(fabs(x->parts[i][0] - y->parts[i][0]) <= tolerance);
            assert_true(fabs(x->parts[i][1] - y->parts[i][1]) <= tolerance);
        }
    }
}

static void assert_same_set(const pf_annotations *x, const pf_annotations *y, double tolerance)
{
    assert_int_equal(x->n_images, y->n_images);
    for (size_t i = 0; i < x->n_images; i++) {
        const pf_image_annotation *a = &x->images[i], *b = &y->images[i];
        assert_string_equal(a->file, b->file);
        assert_string_equal(a->kind, b->kind);
        assert_int_equal(a->width, b->width);
        assert_int_equal(a->height, b->height);
        assert_int_equal(a->n_objects, b->n_objects);
        for (size_t j = 0; j < a->n_objects; j++)
            assert_same_object(&a->objects[j], &b->objects[j], tolerance);
    }
}

static char *to_imglab(const pf_annotations *a, unsigned flags, size_t *len)
{
    size_t size, written = 0;
    assert_int_equal(pf_annotations_imglab_size(a, flags, &size), PF_OK);
    char *text = malloc(size + 1);
    assert_non_null(text);
    assert_int_equal(pf_annotations_imglab_buffer(a, flags, text, size, &written), PF_OK);
    assert_int_equal(written, size);
    text[size] = '\0';
    *len = size;
    return text;
}

/* ---- imglab round trips ------------------------------------------------------------------ */

static void test_round_trip_exact(void **state)
{
    (void)state;
    pf_annotations *a = sample_set(), *b;
    size_t len;
    char *text = to_imglab(a, 0, &len);
    assert_int_equal(pf_annotations_load_buffer(text, len, &b), PF_OK);
    assert_same_set(a, b, 0.0); /* bit for bit */
    /* Hidden parts are not written, yet n_parts survives through parts='7'. */
    size_t parts_written = 0;
    for (const char *p = text; (p = strstr(p, "<part ")) != NULL; p++)
        parts_written++;
    assert_int_equal(parts_written, 5 + 7 + 7);
    assert_non_null(strstr(text, "parts='7'"));
    assert_non_null(strstr(text, "ignore='1'"));
    /* And writing what was read gives the same bytes. */
    size_t len2;
    char *text2 = to_imglab(b, 0, &len2);
    assert_int_equal(len, len2);
    assert_memory_equal(text, text2, len);
    free(text);
    free(text2);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

static void test_round_trip_integer(void **state)
{
    (void)state;
    pf_annotations *a = sample_set(), *b;
    size_t len;
    char *text = to_imglab(a, PF_IMGLAB_INTEGER, &len);
    /* dlib's loader reads only integers: no decimal point or exponent in any number. */
    for (const char *p = strstr(text, "<images>"); *p; p++)
        if (*p == '=' && p[1] == '\'') {
            const char *v = p + 2;
            if ((*v >= '0' && *v <= '9') || *v == '-') {
                for (v++; *v != '\''; v++)
                    assert_true(*v >= '0' && *v <= '9');
            }
        }
    assert_int_equal(pf_annotations_load_buffer(text, len, &b), PF_OK);
    assert_same_set(a, b, 0.5);
    assert_true(b->images[2].objects[0].parts[0][0] == 12346.0);
    assert_true(b->images[0].objects[1].parts[0][0] == -3.0); /* -3.5 + 1/3 rounds to -3 */
    free(text);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

static void test_file_round_trip(void **state)
{
    (void)state;
    char path[] = "/tmp/pf_annotations_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    pf_annotations *a = sample_set(), *b;
    assert_int_equal(pf_annotations_save_imglab(a, 0, path), PF_OK);
    assert_int_equal(pf_annotations_load_file(path, &b), PF_OK);
    assert_same_set(a, b, 0.0);
    pf_annotations_free(b);
    /* A set that cannot be written leaves the file as it was (checked before opening). */
    a->images[0].objects[0].parts[0][0] = NAN;
    assert_int_equal(pf_annotations_save_imglab(a, 0, path), PF_ERR_ARG);
    assert_int_equal(pf_annotations_load_file(path, &b), PF_OK);
    assert_int_equal(b->n_images, 3);
    pf_annotations_free(b);
    remove(path);
    assert_int_equal(pf_annotations_load_file(path, &b), PF_ERR_IO);
    assert_null(b);
    assert_int_equal(pf_annotations_load_file("/tmp", &b), PF_ERR_IO); /* a directory */
    assert_null(b);
    assert_int_equal(pf_annotations_save_imglab(a, 0, "/nonexistent-dir/x.xml"), PF_ERR_ARG);
    a->images[0].objects[0].parts[0][0] = 1;
    assert_int_equal(pf_annotations_save_imglab(a, 0, "/nonexistent-dir/x.xml"), PF_ERR_IO);
    pf_annotations_free(a);
}

static void test_buffer_too_small(void **state)
{
    (void)state;
    pf_annotations *a = sample_set();
    size_t size, written = 77;
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_OK);
    char *buf = malloc(size);
    memset(buf, 'Z', size);
    assert_int_equal(pf_annotations_imglab_buffer(a, 0, buf, size - 1, &written), PF_ERR_SIZE);
    assert_int_equal(written, 77);
    for (size_t i = 0; i < size; i++)
        assert_int_equal(buf[i], 'Z');
    free(buf);
    pf_annotations_free(a);
}

static void test_empty_set(void **state)
{
    (void)state;
    pf_annotations *a, *b;
    assert_int_equal(pf_annotations_new(&a), PF_OK);
    size_t len;
    char *text = to_imglab(a, 0, &len);
    assert_int_equal(pf_annotations_load_buffer(text, len, &b), PF_OK);
    assert_int_equal(b->n_images, 0);
    free(text);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

static void test_many_images(void **state)
{
    (void)state;
    pf_annotations *a, *b;
    assert_int_equal(pf_annotations_new(&a), PF_OK);
    for (size_t i = 0; i < 1000; i++) {
        char name[32];
        snprintf(name, sizeof name, "im%04zu.png", i);
        assert_int_equal(pf_annotations_add_image(a, name, 64, 48, "cube", NULL), PF_OK);
        for (size_t j = 0; j < i % 6; j++) {
            pf_object_annotation o = cube_object((double)i, (double)j);
            assert_int_equal(pf_annotations_add_object(a, i, &o), PF_OK);
        }
    }
    size_t len;
    char *text = to_imglab(a, 0, &len);
    assert_int_equal(pf_annotations_load_buffer(text, len, &b), PF_OK);
    assert_same_set(a, b, 0.0);
    free(text);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

/* ---- reading what others write ----------------------------------------------------------- */

static void test_real_rubik_json(void **state)
{
    (void)state;
    pf_annotations *a;
    assert_int_equal(pf_annotations_load_file(SEEDS "real-rubik-truth.json", &a), PF_OK);
    assert_int_equal(a->n_images, 40);
    for (size_t i = 0; i < 40; i++) {
        char name[32];
        snprintf(name, sizeof name, "rubik_%04zu.jpg", i + 1);
        assert_string_equal(a->images[i].file, name);
        assert_string_equal(a->images[i].kind, "cube");
        assert_true(a->images[i].width == 800 || a->images[i].width == 400);
        assert_int_equal(a->images[i].n_objects, 1);
        const pf_object_annotation *o = &a->images[i].objects[0];
        assert_string_equal(o->label, "cube");
        assert_int_equal(o->n_parts, 7);
        for (size_t k = 0; k < 7; k++) {
            assert_int_equal(o->visible[k], 1);
            /* (one label sits on the border, at y = -0.5) */
            assert_true(o->parts[k][0] >= -0.5 && o->parts[k][0] < (double)a->images[i].width);
            assert_true(o->parts[k][1] >= -0.5 && o->parts[k][1] < (double)a->images[i].height);
        }
    }
    /* The file's order and values, exactly. */
    assert_true(a->images[0].objects[0].parts[0][0] == 335.29411764705884);
    assert_true(a->images[0].objects[0].parts[0][1] == 415.96638655462186);
    assert_true(a->images[39].objects[0].parts[6][0] == 546.3293650793651);
    assert_true(a->images[39].objects[0].parts[6][1] == 275.29761904761904);
    assert_int_equal(a->images[0].height, 600);
    /* Converted to imglab and back it is the same. */
    size_t len;
    pf_annotations *b;
    char *text = to_imglab(a, 0, &len);
    assert_int_equal(pf_annotations_load_buffer(text, len, &b), PF_OK);
    assert_same_set(a, b, 0.0);
    free(text);
    pf_annotations_free(a);
    pf_annotations_free(b);
}

static void test_json_variants(void **state)
{
    (void)state;
    pf_annotations *a;
    const char *text =
        "\xef\xbb\xbf {\"images\": [\n"
        " {\"file\": \"e\\u0301\\ud83d\\ude00.png\", \"kind\": \"empty\", \"cubes\": []},\n"
        " {\"file\": \"b.png\", \"extra\": {\"x\": [1, 2, {\"y\": null}]},\n"
        "  \"cubes\": [{\"corners\": [[1.5, -2e1], null, [3, 4]], \"visible\": [true, true, false]},\n"
        "             {\"corners\": [[0, 0]], \"label\": \" box\\t\"}]},\n"
        " {\"file\": \"\"}]}";
    assert_int_equal(load_text(text, &a), PF_OK);
    assert_int_equal(a->n_images, 3);
    assert_string_equal(a->images[0].file, "e\xcc\x81\xf0\x9f\x98\x80.png");
    assert_string_equal(a->images[0].kind, "empty");
    assert_int_equal(a->images[0].n_objects, 0);
    assert_int_equal(a->images[0].width, 0);
    const pf_object_annotation *o = &a->images[1].objects[0];
    assert_int_equal(o->n_parts, 3);
    assert_true(o->parts[0][0] == 1.5 && o->parts[0][1] == -20.0);
    assert_int_equal(o->visible[0], 1);
    assert_int_equal(o->visible[1], 0); /* null: missing */
    assert_int_equal(o->visible[2], 0); /* given but not visible: its position kept */
    assert_true(o->parts[2][0] == 3 && o->parts[2][1] == 4);
    assert_string_equal(a->images[1].objects[1].label, "box"); /* trimmed, as imglab's are */
    assert_int_equal(a->images[1].objects[1].visible[0], 1);
    assert_string_equal(a->images[2].file, "");
    pf_annotations_free(a);
}

/* What dlib's save_image_dataset_metadata() writes, and what people edit by hand. */
static void test_dlib_layout(void **state)
{
    (void)state;
    pf_annotations *a;
    const char *text =
        "<?xml version='1.0' encoding='ISO-8859-1'?>\n"
        "<?xml-stylesheet type='text/xsl' href='image_metadata_stylesheet.xsl'?>\n"
        "<dataset>\n<name>imglab dataset</name>\n"
        "<comment>Created by imglab tool.</comment>\n"
        "<images>\n"
        "  <image file='images/2008_002470.jpg'>\n"
        "    <box top='181' left='274' width='52' height='53' difficult='1'>\n"
        "      <label> cube </label>\n"
        "      <part name='0' x='300' y='200'/>\n"
        "      <part name='6' x = \"310\" y='-20'></part>\n"
        "    </box>\n"
        "    <box top='10' left='20' width='30' height='40' ignore='1'/>\n"
        "    <!-- <box top='x'/> is a comment -->\n"
        "  </image>\n"
        "  <image file='b&amp;w &#x263A;&#65;.png' width='640' height='480'>\n"
        "    <box top='0' left='0' width='5' height='5'><label><![CDATA[c<b>]]>&lt;</label>"
        "<unknown a='1'><part name='1' x='1' y='1'/></unknown></box>\n"
        "  </image>\n"
        "</images>\n</dataset>";
    assert_int_equal(load_text(text, &a), PF_OK);
    assert_int_equal(a->n_images, 2);
    assert_string_equal(a->images[0].file, "images/2008_002470.jpg");
    assert_int_equal(a->images[0].width, 0);
    assert_int_equal(a->images[0].n_objects, 2);
    const pf_object_annotation *o = &a->images[0].objects[0];
    assert_string_equal(o->label, "cube");
    assert_true(o->box[0] == 274 && o->box[1] == 181 && o->box[2] == 52 && o->box[3] == 53);
    assert_int_equal(o->n_parts, 7);
    assert_int_equal(o->visible[0], 1);
    for (int i = 1; i < 6; i++)
        assert_int_equal(o->visible[i], 0);
    assert_true(o->parts[6][0] == 310 && o->parts[6][1] == -20);
    assert_int_equal(o->ignore, 0);
    assert_int_equal(a->images[0].objects[1].ignore, 1);
    assert_int_equal(a->images[0].objects[1].n_parts, 0);
    assert_string_equal(a->images[1].file, "b&w \xe2\x98\xba" "A.png");
    assert_string_equal(a->images[1].objects[0].label, "c<b><");
    assert_int_equal(a->images[1].objects[0].n_parts, 0); /* a part not under <box> is skipped */
    pf_annotations_free(a);
}

static void test_latin1(void **state)
{
    (void)state;
    pf_annotations *a;
    /* Not UTF-8, declared ISO-8859-1: e9 is U+00E9. */
    assert_int_equal(load_text("<?xml version=\"1.0\" encoding=\"iso-8859-1\"?><dataset><images>"
                               "<image file='caf\xe9.png'/></images></dataset>", &a), PF_OK);
    assert_string_equal(a->images[0].file, "caf\xc3\xa9.png");
    pf_annotations_free(a);
    /* Valid UTF-8 under the same declaration (what dlib writes on Linux): taken as UTF-8. */
    assert_int_equal(load_text("<?xml version='1.0' encoding='ISO-8859-1'?><dataset><images>"
                               "<image file='caf\xc3\xa9.png'/></images></dataset>", &a), PF_OK);
    assert_string_equal(a->images[0].file, "caf\xc3\xa9.png");
    pf_annotations_free(a);
    expect_failure("<dataset><images><image file='caf\xe9.png'/></images></dataset>", PF_ERR_PARSE);
    expect_failure("<?xml version='1.0' encoding='UTF-16'?><dataset>\xff</dataset>",
                   PF_ERR_UNSUPPORTED);
}

/* ---- hostile and malformed input --------------------------------------------------------- */

static void test_truncated(void **state)
{
    (void)state;
    pf_annotations *a = sample_set(), *b;
    size_t len;
    char *text = to_imglab(a, 0, &len);
    size_t end = (size_t)(strstr(text, "</dataset>") - text) + strlen("</dataset>");
    for (size_t n = 0; n < end; n++) {
        b = (pf_annotations *)&b;
        enum pf_status s = pf_annotations_load_buffer(text, n, &b);
        if (s != PF_ERR_PARSE && s != PF_ERR_FORMAT)
            fail_msg("prefix of %zu bytes gave status %d", n, s);
        assert_null(b);
    }
    free(text);
    /* The same for the real JSON. */
    FILE *f = fopen(SEEDS "real-rubik-truth.json", "rb");
    assert_non_null(f);
    char *json = malloc(1 << 20);
    size_t n = fread(json, 1, 1 << 20, f);
    fclose(f);
    while (n > 0 && (json[n - 1] == '\n' || json[n - 1] == ' '))
        n--;
    for (size_t k = 0; k < n; k += 7) {
        enum pf_status s = pf_annotations_load_buffer(json, k, &b);
        assert_true(s == PF_ERR_PARSE || s == PF_ERR_FORMAT);
        assert_null(b);
    }
    assert_int_equal(pf_annotations_load_buffer(json, n, &b), PF_OK);
    pf_annotations_free(b);
    free(json);
    pf_annotations_free(a);
}

static char *repeat(const char *head, const char *unit, size_t times, const char *tail)
{
    size_t u = strlen(unit);
    char *s = malloc(strlen(head) + u * times + strlen(tail) + 1);
    strcpy(s, head);
    char *p = s + strlen(head);
    for (size_t i = 0; i < times; i++, p += u)
        memcpy(p, unit, u);
    strcpy(p, tail);
    return s;
}

static void test_deep_nesting(void **state)
{
    (void)state;
    /* Deeper than the limits, and far deeper (no stack overflow). */
    size_t depths[] = {70, 100000};
    for (size_t d = 0; d < 2; d++) {
        char *json = repeat("{\"images\": [{\"file\": \"a\", \"x\": ", "[", depths[d], "");
        expect_failure(json, PF_ERR_PARSE);
        free(json);
        char *head = repeat("<dataset>", "<a>", depths[d], "");
        char *xml = repeat(head, "</a>", depths[d], "</dataset>");
        expect_failure(xml, PF_ERR_PARSE);
        free(head);
        free(xml);
    }
    /* Within the limits it is fine. */
    char *head = repeat("<dataset>", "<a>", 60, "");
    char *xml = repeat(head, "</a>", 60, "</dataset>");
    pf_annotations *a;
    assert_int_equal(load_text(xml, &a), PF_OK);
    pf_annotations_free(a);
    free(head);
    free(xml);
}

static void test_bad_numbers(void **state)
{
    (void)state;
    const char *bad_json_numbers[] = {"1e999", "-1e400", "NaN", "nan", "Infinity", "-Infinity",
                                      "01", "1.", ".5", "+1", "1e", "0x10", "1.5.2", "--1",
                                      "2e9", "\"3\"", "true", "[1]", "1 2"};
    for (size_t i = 0; i < sizeof bad_json_numbers / sizeof bad_json_numbers[0]; i++) {
        char text[256];
        snprintf(text, sizeof text,
                 "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[%s, 1]]}]}]}",
                 bad_json_numbers[i]);
        expect_failure(text, PF_ERR_PARSE);
    }
    const char *bad_xml_numbers[] = {"1e999", "nan", "NaN", "inf", "0x10", "", " ", "1,5",
                                     "5px", "1e9999999999", "3e9", "--2"};
    for (size_t i = 0; i < sizeof bad_xml_numbers / sizeof bad_xml_numbers[0]; i++) {
        char text[256];
        snprintf(text, sizeof text,
                 "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>"
                 "<part name='0' x='%s' y='1'/></box></image></images></dataset>",
                 bad_xml_numbers[i]);
        expect_failure(text, PF_ERR_PARSE);
    }
    expect_failure("{\"images\": [{\"file\": \"a\", \"width\": -640}]}", PF_ERR_PARSE);
    expect_failure("{\"images\": [{\"file\": \"a\", \"width\": 640.5}]}", PF_ERR_PARSE);
    expect_failure("{\"images\": [{\"file\": \"a\", \"width\": 1e300}]}", PF_ERR_PARSE);
    expect_failure("<dataset><images><image file='a' width='-1'/></images></dataset>",
                   PF_ERR_PARSE);
    expect_failure("<dataset><images><image file='a'><box top='0' left='0' width='-1' "
                   "height='1'/></image></images></dataset>", PF_ERR_PARSE);
    expect_failure("<dataset><images><image file='a'><box top='0' left='0' width='1' height='1' "
                   "parts='33'/></image></images></dataset>", PF_ERR_PARSE);
}

static void test_missing_fields_and_wrong_types(void **state)
{
    (void)state;
    const char *json[] = {
        "{}",
        "{\"images\": {}}",
        "{\"images\": [{\"cubes\": []}]}",
        "{\"images\": [{\"file\": 3}]}",
        "{\"images\": [{\"file\": null}]}",
        "{\"images\": [3]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": {}}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [[]]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": \"abc\"}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[1]]}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[1, 2, 3]]}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [{\"x\": 1}]}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[1, 2]], \"visible\": [1]}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[1, 2]], \"visible\": []}]}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [[1, 2]], \"visible\": true}]}]}",
        "{\"images\": [{\"file\": \"a\", \"kind\": 1}]}",
        "{\"images\": [{\"file\": \"a\", \"width\": \"640\"}]}",
        "{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [], \"label\": 5}]}]}",
    };
    for (size_t i = 0; i < sizeof json / sizeof json[0]; i++)
        expect_failure(json[i], PF_ERR_PARSE);
    const char *xml[] = {
        "<dataset><images><image/></images></dataset>",
        "<dataset><images><image file='a'><box left='0' width='1' height='1'/></image></images>"
        "</dataset>",
        "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>"
        "<part name='0' y='1'/></box></image></images></dataset>",
        "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>"
        "<part x='0' y='1'/></box></image></images></dataset>",
        "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>"
        "<part name='' x='0' y='1'/></box></image></images></dataset>",
        "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>"
        "<part name='1' x='0' y='1'/><part name='1' x='0' y='1'/></box></image></images>"
        "</dataset>",
        "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1' "
        "ignore='yes'/></image></images></dataset>",
    };
    for (size_t i = 0; i < sizeof xml / sizeof xml[0]; i++)
        expect_failure(xml[i], PF_ERR_PARSE);
}

static void test_malformed_xml(void **state)
{
    (void)state;
    const char *xml[] = {
        "<dataset>",
        "<dataset></datasets>",
        "<dataset></dataset><dataset></dataset>",
        "<dataset></dataset>trailing",
        "<dataset><images></dataset></images>",
        "<dataset a='1' a='2'></dataset>",
        "<dataset a='1'b='2'></dataset>",
        "<dataset a=1></dataset>",
        "<dataset a='<'></dataset>",
        "<dataset a='&bogus;'></dataset>",
        "<dataset a='&#0;'></dataset>",
        "<dataset a='&#xD800;'></dataset>",
        "<dataset a='&#x110000;'></dataset>",
        "<dataset a='&#99999999999999999999;'></dataset>",
        "<dataset a='&#;'></dataset>",
        "<dataset a='&amp'></dataset>",
        "<dataset>text & more</dataset>",
        "<dataset>]]></dataset>",
        "<dataset><![CDATA[never closed</dataset>",
        "<dataset><!-- never closed</dataset>",
        "<dataset><!-- a -- b --></dataset>",
        "<dataset><!ELEMENT x></dataset>",
        "<dataset>\x01</dataset>",
        "<dataset>\xef\xbf\xbe</dataset>",
        "<dataset>\xc0\xaf</dataset>",
        "<dataset>\xed\xa0\x80</dataset>",
        "<dataset>\xf4\x90\x80\x80</dataset>",
        "<dataset>\xe2\x82</dataset>",
        "<1dataset></1dataset>",
        "< dataset></dataset>",
        "<? ?><dataset></dataset>",
        "<dataset></dataset><!-- x",
    };
    for (size_t i = 0; i < sizeof xml / sizeof xml[0]; i++)
        expect_failure(xml[i], PF_ERR_PARSE);
    expect_failure("<!DOCTYPE lolz [<!ENTITY lol \"lol\">]><dataset>&lol;</dataset>",
                   PF_ERR_UNSUPPORTED);
    expect_failure("<not-imglab></not-imglab>", PF_ERR_FORMAT);
    expect_failure("hello", PF_ERR_FORMAT);
    expect_failure("text<dataset></dataset>", PF_ERR_FORMAT);
    expect_failure("", PF_ERR_FORMAT);
    expect_failure("  \n ", PF_ERR_PARSE);
    expect_failure("[1, 2]", PF_ERR_FORMAT);
}

static void test_unsupported(void **state)
{
    (void)state;
    const char *box = "<dataset><images><image file='a'><box top='0' left='0' width='1' height='1'>";
    const char *end = "</box></image></images></dataset>";
    const char *inner[] = {
        "<part name='nose' x='0' y='1'/>",
        "<part name='32' x='0' y='1'/>",
        "<part name='1000' x='0' y='1'/>",
        "<label>a label much longer than thirty-one bytes</label>",
    };
    for (size_t i = 0; i < sizeof inner / sizeof inner[0]; i++) {
        char text[512];
        snprintf(text, sizeof text, "%s%s%s", box, inner[i], end);
        expect_failure(text, PF_ERR_UNSUPPORTED);
    }
    expect_failure("<dataset><images><image file='a' kind='a kind much longer than 31 bytes'/>"
                   "</images></dataset>", PF_ERR_UNSUPPORTED);
    char *many = repeat("{\"images\": [{\"file\": \"a\", \"cubes\": [{\"corners\": [", "[1, 2],",
                        32, "[1, 2]]}]}]}");
    expect_failure(many, PF_ERR_UNSUPPORTED);
    free(many);
}

static void test_non_utf8_json(void **state)
{
    (void)state;
    const char *strings[] = {"\xff", "\xc0\xaf", "\xed\xa0\x80", "\xe2\x82", "\xf8\x88\x80\x80\x80",
                             "\\ud800", "\\udc00", "\\ud800\\u0041", "\\u0000", "\\x41",
                             "\\u12", "\t", "\x1f"};
    for (size_t i = 0; i < sizeof strings / sizeof strings[0]; i++) {
        char text[256];
        snprintf(text, sizeof text, "{\"images\": [{\"file\": \"%s\"}]}", strings[i]);
        expect_failure(text, PF_ERR_PARSE);
    }
}

static void test_bad_arguments(void **state)
{
    (void)state;
    pf_annotations *a;
    size_t size;
    assert_int_equal(pf_annotations_load_buffer(NULL, 4, &a), PF_ERR_NULL);
    assert_null(a);
    assert_int_equal(pf_annotations_load_buffer("{}", 2, NULL), PF_ERR_NULL);
    assert_int_equal(pf_annotations_load_file(NULL, &a), PF_ERR_NULL);
    assert_int_equal(pf_annotations_load_buffer("{}", PF_ANNOTATIONS_MAX_BYTES + 1, &a),
                     PF_ERR_SIZE);
    assert_int_equal(pf_annotations_new(NULL), PF_ERR_NULL);
    pf_annotations_free(NULL);
    assert_int_equal(pf_annotations_imglab_size(NULL, 0, &size), PF_ERR_NULL);

    assert_int_equal(pf_annotations_new(&a), PF_OK);
    assert_int_equal(pf_annotations_imglab_size(a, 0, NULL), PF_ERR_NULL);
    assert_int_equal(pf_annotations_imglab_size(a, 8, &size), PF_ERR_ARG);
    assert_int_equal(pf_annotations_add_image(a, NULL, 0, 0, NULL, NULL), PF_ERR_NULL);
    assert_int_equal(pf_annotations_add_image(a, "x", 0, 0, "a kind longer than 31 bytes.....", NULL),
                     PF_ERR_ARG);
    pf_object_annotation o = cube_object(1, 2);
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_ERR_NOT_FOUND);
    assert_int_equal(pf_annotations_add_image(a, "x", 0, 0, NULL, NULL), PF_OK);
    assert_int_equal(pf_annotations_add_object(a, 0, NULL), PF_ERR_NULL);
    o.n_parts = PF_MAX_PARTS + 1;
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_ERR_ARG);
    o = cube_object(1, 2);
    o.parts[3][1] = INFINITY;
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_ERR_ARG);
    o = cube_object(1, 2);
    o.box[2] = -1;
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_ERR_ARG);
    o = cube_object(1, 2);
    memset(o.label, 'x', sizeof o.label);
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_ERR_ARG);
    assert_int_equal(a->images[0].n_objects, 0);

    /* What XML cannot carry is refused when writing. */
    o = cube_object(1, 2);
    strcpy(o.label, "bell\x07");
    assert_int_equal(pf_annotations_add_object(a, 0, &o), PF_OK);
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_ERR_ARG);
    strcpy(a->images[0].objects[0].label, "bad \xff utf-8");
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_ERR_ARG);
    strcpy(a->images[0].objects[0].label, "ok");
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_OK);
    a->images[0].objects[0].parts[0][0] = 2e9; /* out of any image */
    assert_int_equal(pf_annotations_imglab_size(a, 0, &size), PF_ERR_ARG);
    pf_annotations_free(a);
}

/* ---- the JSON reader itself -------------------------------------------------------------- */

static void test_json_reader(void **state)
{
    (void)state;
    const char *text = "{\"a\": [1, -2.5e-3, true, false, null, \"s\\\"\\\\\\/\\b\\f\\n\\r\\t\\u00e9\"],"
                       " \"b\": {\"c\": {}}, \"a\": 0, \"d\": [[], [[]]]}";
    pf__json_doc *doc;
    assert_int_equal(pf__json_parse(text, strlen(text), PF__JSON_DEFAULT_DEPTH, &doc), PF_OK);
    const pf__json *root = pf__json_root(doc);
    assert_int_equal(pf__json_type_of(root), PF__JSON_OBJECT);
    assert_int_equal(pf__json_count(root), 4);
    const pf__json *a = pf__json_get(root, "a"); /* the first of two */
    assert_int_equal(pf__json_type_of(a), PF__JSON_ARRAY);
    assert_int_equal(pf__json_count(a), 6);
    double v;
    bool b;
    assert_true(pf__json_number(pf__json_at(a, 0), &v) && v == 1);
    assert_true(pf__json_number(pf__json_at(a, 1), &v) && v == -2.5e-3);
    assert_true(pf__json_bool(pf__json_at(a, 2), &b) && b);
    assert_true(pf__json_bool(pf__json_at(a, 3), &b) && !b);
    assert_int_equal(pf__json_type_of(pf__json_at(a, 4)), PF__JSON_NULL);
    size_t len;
    assert_string_equal(pf__json_string(pf__json_at(a, 5), &len), "s\"\\/\b\f\n\r\t\xc3\xa9");
    assert_int_equal(len, 11);
    assert_null(pf__json_at(a, 6));
    assert_false(pf__json_number(pf__json_at(a, 2), &v));
    assert_int_equal(pf__json_count(pf__json_get(pf__json_get(root, "b"), "c")), 0);
    assert_null(pf__json_get(pf__json_get(root, "b"), "missing"));
    assert_null(pf__json_get(a, "a")); /* not an object */
    const pf__json *d = pf__json_get(root, "d");
    assert_int_equal(pf__json_count(pf__json_at(d, 1)), 1);
    assert_int_equal(pf__json_count(pf__json_at(pf__json_at(d, 1), 0)), 0);
    /* Iteration visits the members in order, with their keys. */
    const char *keys[] = {"a", "b", "a", "d"};
    size_t i = 0;
    for (const pf__json *m = pf__json_child(root); m; m = pf__json_next(m), i++)
        assert_string_equal(pf__json_key(m), keys[i]);
    assert_int_equal(i, 4);
    pf__json_free(doc);

    const char *bad[] = {"", " ", "[1,]", "{\"a\":1,}", "[1 2]", "{\"a\" 1}", "{1: 2}",
                         "[1] [2]", "// c\n1", "/* c */ 1", "'s'", "tru", "nul", "[", "]",
                         "{\"a\":}", "\"unterminated", "[\"\\u00\"]", "\xef\xbb", "1\x00"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        doc = (pf__json_doc *)&doc;
        size_t n = k == sizeof bad / sizeof bad[0] - 1 ? 2 : strlen(bad[k]);
        assert_int_equal(pf__json_parse(bad[k], n, PF__JSON_DEFAULT_DEPTH, &doc), PF_ERR_PARSE);
        assert_null(doc);
    }
    /* Depth: exactly the limit parses, one more does not. */
    char *deep = repeat("", "[", 5, "]]]]]");
    assert_int_equal(pf__json_parse(deep, strlen(deep), 5, &doc), PF_OK);
    pf__json_free(doc);
    assert_int_equal(pf__json_parse(deep, strlen(deep), 4, &doc), PF_ERR_PARSE);
    free(deep);
    assert_int_equal(pf__json_parse("1", 1, 0, &doc), PF_ERR_ARG);
    assert_int_equal(pf__json_parse("1", 1, PF__JSON_MAX_DEPTH + 1, &doc), PF_ERR_ARG);
    assert_int_equal(pf__json_parse(NULL, 1, 8, &doc), PF_ERR_NULL);
    assert_int_equal(pf__json_parse("1", 1, 8, NULL), PF_ERR_NULL);
    /* A scalar document; surrogate pairs. */
    assert_int_equal(pf__json_parse(" \"\\ud83d\\ude00\" ", 16, 8, &doc), PF_OK);
    assert_string_equal(pf__json_string(pf__json_root(doc), NULL), "\xf0\x9f\x98\x80");
    pf__json_free(doc);
}

static void test_number_helpers(void **state)
{
    (void)state;
    const double values[] = {0, 1, -1, 0.1, 1.0 / 3.0, 335.29411764705884, 1e-7, 123456789.125,
                             -2.5e-300, 1.7976931348623157e308, 4.9e-324, 5e-324};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++) {
        char text[PF__NUMBER_CHARS];
        size_t n = pf__format_number(values[i], text);
        double back;
        assert_int_equal(n, strlen(text));
        assert_true(pf__parse_number(text, n, &back));
        assert_true(back == values[i]);
    }
    char text[PF__NUMBER_CHARS];
    pf__format_number(0.1, text);
    assert_string_equal(text, "0.1");
    pf__format_number(640, text);
    assert_string_equal(text, "640");
    double v;
    assert_false(pf__parse_number("1e309", 5, &v));
    assert_false(pf__parse_number("", 0, &v));
    assert_false(pf__parse_number(NULL, 3, &v));
    assert_true(pf__parse_number("1e-400", 6, &v) && v == 0); /* underflow is finite */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip_exact),
        cmocka_unit_test(test_round_trip_integer),
        cmocka_unit_test(test_file_round_trip),
        cmocka_unit_test(test_buffer_too_small),
        cmocka_unit_test(test_empty_set),
        cmocka_unit_test(test_many_images),
        cmocka_unit_test(test_real_rubik_json),
        cmocka_unit_test(test_json_variants),
        cmocka_unit_test(test_dlib_layout),
        cmocka_unit_test(test_latin1),
        cmocka_unit_test(test_truncated),
        cmocka_unit_test(test_deep_nesting),
        cmocka_unit_test(test_bad_numbers),
        cmocka_unit_test(test_missing_fields_and_wrong_types),
        cmocka_unit_test(test_malformed_xml),
        cmocka_unit_test(test_unsupported),
        cmocka_unit_test(test_non_utf8_json),
        cmocka_unit_test(test_bad_arguments),
        cmocka_unit_test(test_json_reader),
        cmocka_unit_test(test_number_helpers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
