/*  broker_allowed.h - the public keys --allow lets in: a strict reader of
    the directory of certificates, and a cheap check that it has changed.

    czmq's zcertstore handed every file of the directory to zconfig_load,
    which in czmq 4.2.1 leaks each file that is no certificate (177 bytes,
    again on every re-read) and prints its parse error on stdout. This
    reader reads only what it has checked, with proto/ff_curve.c's bounded
    certificate reader:

    - the directory itself, not its subdirectories;
    - names starting with '.' (editors' and cp's temporary files) and names
      ending in "_secret" are passed over without a word;
    - every other entry is stat'ed (a symlink to a certificate counts): a
      directory, anything but a regular file, a file over FF_CURVE_CERT_MAX
      (64 KiB), an empty one, one that does not read, or one with no
      curve/public-key of 40 Z85 characters (32 bytes, not all zero) gives
      no key and one note, naming the file and why;
    - at most max_keys files give a key (BROKER_ALLOWED_MAX_KEYS, 100,000,
      for the broker); the files past it are counted in one note;
    - at most BROKER_ALLOWED_NOTES notes about single files are written per
      read, then one note counting the rest.

    A directory that cannot be opened (removed, not readable) allows no
    one until it can be, with a note saying why.

        broker_allowed_t *allowed = broker_allowed_new (dir, 0, NULL, NULL);
        if (broker_allowed_changed (allowed))
            broker_allowed_read (allowed);
        bool in = broker_allowed_has (allowed, key);
        broker_allowed_destroy (&allowed);
*/
#ifndef BROKER_ALLOWED_H_INCLUDED
#define BROKER_ALLOWED_H_INCLUDED

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

//  The most keys an --allow directory gives the broker (3.2 MB of keys).
#define BROKER_ALLOWED_MAX_KEYS 100000

//  The most notes about single files one read writes.
#define BROKER_ALLOWED_NOTES 20

typedef struct _broker_allowed_t broker_allowed_t;

//  Where a note goes: one line (without a newline), such as
//  "CURVE: --allow: skipped /etc/allowed/junk: not a CURVE certificate (...)".
typedef void (broker_allowed_note_fn) (void *arg, const char *line);

//  An allow-list of the directory `dir` (the path is copied), holding at
//  most max_keys keys (0: BROKER_ALLOWED_MAX_KEYS). It is empty until
//  broker_allowed_read. note gets each note, with arg (NULL: broker_log).
//  NULL only when memory runs out.
broker_allowed_t *broker_allowed_new (const char *dir, size_t max_keys,
                                      broker_allowed_note_fn *note, void *arg);

//  Free the list and null *self_p; safe on NULL and twice.
void broker_allowed_destroy (broker_allowed_t **self_p);

//  True when the directory differs from when it was last read (or was
//  never read): an entry added, removed or renamed, or a file whose size,
//  modification time, change time or inode differs. One readdir and one
//  stat a name, no file opened; hidden and "_secret" names do not count.
//  Also true for a few seconds after a read that saw a file changed in
//  the last two seconds: a second write within the file system's clock
//  tick would leave the same size and times (git's "racily clean" files).
bool broker_allowed_changed (broker_allowed_t *self);

//  Read the directory as the header says, replacing the keys held: the
//  new list is complete before the old is dropped. Writes the notes, and
//  one summary note of the keys allowed and the files skipped, unless
//  they and the keys are those of the last read of an unchanged directory
//  (a racy one read again): notes come once a change. The number of keys
//  now held (duplicates counted once).
size_t broker_allowed_read (broker_allowed_t *self);

//  True when the 32-byte key is in the list (a binary search).
bool broker_allowed_has (broker_allowed_t *self, const uint8_t key[32]);

//  The number of keys held.
size_t broker_allowed_size (broker_allowed_t *self);

//  The number of files the last read skipped (no key from them, or past
//  the limit).
size_t broker_allowed_skipped (broker_allowed_t *self);

#endif
