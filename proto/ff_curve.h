/*  ff_curve.h - CURVE certificates (docs/security.md): reading the files
    `footfall keygen` (czmq's zcert) writes, and making a socket a CURVE
    client with them.

    A certificate is ZPL text (rfc.zeromq.org/spec/4): a "curve" section
    at the left margin whose indented lines hold `public-key = "Z85"` and,
    in the secret half, `secret-key = "Z85"`. The text is read here, not by
    czmq's zconfig (which prints its parse errors on stdout and leaks on
    them): a file over 64 KiB is none, every byte is bounds-checked, and
    every error names the file and what was wrong.
*/
#ifndef FF_CURVE_H_INCLUDED
#define FF_CURVE_H_INCLUDED

#include "ff_error.h"

#include <stdbool.h>

//  The most a certificate file may hold (zcert writes about 400 bytes):
//  a larger file is not read, and is refused as none.
#define FF_CURVE_CERT_MAX 65536

//  A key as Z85 text: 40 characters (32 bytes) and the terminator.
#define FF_CURVE_KEY_TXT 41

typedef struct
{
    char public_key[FF_CURVE_KEY_TXT];
    char secret_key[FF_CURVE_KEY_TXT]; //  "" when none was read
} ff_curve_cert_t;

//  Load a certificate: the public half PATH, or the pair PATH_secret, as
//  zcert_save writes them. need_secret: one's own certificate, refused
//  without its secret key; given the public half, the pair is read from
//  PATH_secret beside it when that holds the same public key. A secret key
//  is taken only from a file no other user may read or write (mode 0600,
//  as keygen writes it: ssh's rule), and only when it is the public key's
//  own (the pair checked with libsodium). need_secret false (the server's
//  key, a certificate in the broker's --allow): only the public key is
//  read, never a secret file. Only a regular file of at most
//  FF_CURVE_CERT_MAX bytes is read (a FIFO is refused, not waited on).
//  0, or -1 with err (FF_EINVAL) naming the file and what was wrong (the
//  errno text when it cannot be read). *cert is zeroed first.
int ff_curve_cert_load (const char *path, bool need_secret, ff_curve_cert_t *cert, ff_err_t *err);

//  Wipe a certificate's keys from memory (sodium_memzero) once they have
//  been given to the sockets that need them.
void ff_curve_cert_wipe (ff_curve_cert_t *cert);

//  Make a CURVE socket of `socket` (a zsock_t *) before it connects: a
//  client of the server whose public key is server_key (Z85), with cert's
//  keys.
void ff_curve_client_apply (void *socket, const ff_curve_cert_t *cert, const char *server_key);

#endif
