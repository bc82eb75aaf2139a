/*  ff_curve.c - CURVE certificates: a bounded ZPL reader, and CURVE
    client sockets. */
#include "ff_curve.h"

#include <czmq.h>
#include <errno.h>
#include <fcntl.h>
#include <sodium.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

//  The text of a file, NUL-terminated (malloc'ed, *size bytes with the
//  terminator), its mode in *mode; NULL with why it could not be read in
//  *why. Opened without blocking, so that a FIFO put where a certificate
//  was expected is refused rather than waited on for ever.
static char *
s_read_small (const char *path, size_t *size, mode_t *mode, const char **why)
{
    int fd = open (path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
        *why = strerror (errno);
        return NULL;
    }
    struct stat info;
    *why = fstat (fd, &info)                  ? strerror (errno)
           : S_ISDIR (info.st_mode)           ? "a directory, not a certificate"
           : !S_ISREG (info.st_mode)          ? "not a regular file"
           : info.st_size > FF_CURVE_CERT_MAX ? "larger than a certificate can be (64 KiB)"
                                              : NULL;
    char *text = NULL;
    if (!*why) {
        *size = (size_t) info.st_size + 1;
        *mode = info.st_mode;
        text = calloc (1, *size);
        size_t got = 0;
        while (text && got < *size - 1) {
            ssize_t n = read (fd, text + got, *size - 1 - got);
            if (n < 0 && errno == EINTR)
                continue;
            if (n <= 0)
                break;
            got += (size_t) n;
        }
        if (!text || got != *size - 1) {
            *why = text ? "it changed while it was read" : "out of memory";
            if (text)
                sodium_memzero (text, *size);
            free (text);
            text = NULL;
        }
    }
    close (fd);
    return text;
}

//  A 40-character Z85 key that decodes to anything but zeros (czmq's way of
//  writing "no secret key"), into bytes.
static bool
s_key_decode (const char *text, size_t length, uint8_t bytes[32])
{
    char key[FF_CURVE_KEY_TXT];
    if (length != FF_CURVE_KEY_TXT - 1)
        return false;
    memcpy (key, text, length);
    key[length] = '\0';
    bool valid = zmq_z85_decode (bytes, key) != NULL;
    uint8_t any = 0;
    for (int i = 0; valid && i < 32; i++)
        any |= bytes[i];
    sodium_memzero (key, sizeof key);
    return valid && any;
}

static bool
s_is_blank (char c)
{
    return c == ' ' || c == '\t';
}

//  One line's `name = value` under "curve": the key named, when its value
//  is a valid key, copied into cert.
static void
s_parse_value (const char *name, size_t name_length, const char *at, const char *end,
               ff_curve_cert_t *cert)
{
    while (at < end && s_is_blank (*at))
        at++;
    if (at >= end || *at != '=')
        return;
    at++;
    while (at < end && s_is_blank (*at))
        at++;
    const char *value = at, *value_end = NULL;
    if (at < end && (*at == '"' || *at == '\'')) {
        value = at + 1;
        value_end = memchr (value, *at, (size_t) (end - value));
    } else {
        value_end = value;
        while (value_end < end && !s_is_blank (*value_end) && *value_end != '#'
               && *value_end != '\r')
            value_end++;
    }
    char *key = NULL;
    if (name_length == 10 && memcmp (name, "public-key", 10) == 0)
        key = cert->public_key;
    else if (name_length == 10 && memcmp (name, "secret-key", 10) == 0)
        key = cert->secret_key;
    uint8_t bytes[32];
    if (key && value_end && s_key_decode (value, (size_t) (value_end - value), bytes)) {
        memcpy (key, value, FF_CURVE_KEY_TXT - 1);
        key[FF_CURVE_KEY_TXT - 1] = '\0';
    }
    sodium_memzero (bytes, sizeof bytes);
}

//  The keys of a certificate's text: lines read one at a time, bounded by
//  the text; '#' starts a comment; values quoted with " or ' or bare. A NUL
//  inside ends the text there. 0 when it has a valid public key.
static int
s_parse_cert (const char *text, ff_curve_cert_t *cert)
{
    bool in_curve = false;
    for (const char *line = text; *line;) {
        const char *end = strchr (line, '\n');
        if (!end)
            end = line + strlen (line);
        const char *at = line;
        while (at < end && s_is_blank (*at))
            at++;
        bool indented = at > line;
        const char *name = at;
        while (at < end && !s_is_blank (*at) && *at != '=' && *at != '#' && *at != '\r')
            at++;
        size_t name_length = (size_t) (at - name);
        if (name_length && !indented)
            in_curve = name_length == 5 && memcmp (name, "curve", 5) == 0;
        else if (name_length && in_curve)
            s_parse_value (name, name_length, at, end, cert);
        line = *end ? end + 1 : end;
    }
    return cert->public_key[0] ? 0 : -1;
}

//  True when secret is public's own secret key.
static bool
s_is_pair (const ff_curve_cert_t *cert)
{
    uint8_t public_key[32], secret_key[32], derived[32];
    bool pair = s_key_decode (cert->public_key, strlen (cert->public_key), public_key)
                && s_key_decode (cert->secret_key, strlen (cert->secret_key), secret_key)
                && sodium_init () >= 0 && crypto_scalarmult_base (derived, secret_key) == 0
                && sodium_memcmp (derived, public_key, 32) == 0;
    sodium_memzero (secret_key, sizeof secret_key);
    sodium_memzero (derived, sizeof derived);
    return pair;
}

//  Read a certificate file into *cert (zeroed first). 0; -1 with err.
//  want_secret: its secret key is kept (and then checked: private, and the
//  pair), else dropped.
static int
s_cert_file (const char *path, bool want_secret, ff_curve_cert_t *cert, ff_err_t *err)
{
    memset (cert, 0, sizeof *cert);
    size_t size = 0;
    mode_t mode = 0;
    const char *why = NULL;
    char *text = s_read_small (path, &size, &mode, &why);
    if (!text)
        return ff_err_set (err, FF_EINVAL, "%s: %s", path, why);
    int rc = s_parse_cert (text, cert);
    sodium_memzero (text, size);
    free (text);
    if (rc)
        return ff_err_set (err, FF_EINVAL,
                           "%s: not a CURVE certificate (no curve/public-key of 40 Z85 "
                           "characters: make one with `footfall keygen`)",
                           path);
    if (!want_secret || !cert->secret_key[0]) {
        sodium_memzero (cert->secret_key, sizeof cert->secret_key);
        return 0;
    }
    if (mode & 077) {
        ff_curve_cert_wipe (cert);
        return ff_err_set (err, FF_EINVAL,
                           "%s: a secret key other users may read or write (mode %04o): "
                           "chmod 600 it",
                           path, (unsigned) (mode & 07777));
    }
    if (!s_is_pair (cert)) {
        ff_curve_cert_wipe (cert);
        return ff_err_set (err, FF_EINVAL,
                           "%s: its secret key is not its public key's (a damaged or "
                           "hand-edited certificate: make a new one with `footfall keygen`)",
                           path);
    }
    return 0;
}

int
ff_curve_cert_load (const char *path, bool need_secret, ff_curve_cert_t *cert, ff_err_t *err)
{
    memset (cert, 0, sizeof *cert);
    if (!path || !*path)
        return ff_err_set (err, FF_EINVAL, "a certificate file is needed");
    if (s_cert_file (path, need_secret, cert, err))
        return -1;
    if (!need_secret || cert->secret_key[0])
        return 0;
    //  The public half, with its secret half beside it (as zcert_save
    //  writes them): the pair, when the secret one holds the same public key.
    char secret_path[4200];
    ff_curve_cert_t pair;
    if (snprintf (secret_path, sizeof secret_path, "%s_secret", path) < (int) sizeof secret_path
        && access (secret_path, F_OK) == 0) {
        if (s_cert_file (secret_path, true, &pair, err))
            return -1;
        if (streq (pair.public_key, cert->public_key))
            memcpy (cert->secret_key, pair.secret_key, sizeof cert->secret_key);
        ff_curve_cert_wipe (&pair);
    }
    if (!cert->secret_key[0])
        return ff_err_set (err, FF_EINVAL,
                           "%s: the certificate has no secret key (give the NAME_secret file "
                           "`footfall keygen NAME` wrote, or NAME beside a readable NAME_secret)",
                           path);
    return 0;
}

void
ff_curve_cert_wipe (ff_curve_cert_t *cert)
{
    if (cert)
        sodium_memzero (cert, sizeof *cert);
}

void
ff_curve_client_apply (void *socket, const ff_curve_cert_t *cert, const char *server_key)
{
    zsock_set_curve_serverkey (socket, server_key);
    zsock_set_curve_publickey (socket, cert->public_key);
    zsock_set_curve_secretkey (socket, cert->secret_key);
}
