/*  cmd_keygen.c - footfall keygen NAME: a CURVE certificate pair, as czmq's
    zcert writes it: NAME (the public key) and NAME_secret (both keys, mode
    0600). docs/security.md says where each goes.
*/
#include "cli.h"

#include <czmq.h>
#include <errno.h>
#include <getopt.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define S_COMMAND "keygen"

//  Write one half of the pair beside its final name, then rename it there,
//  so a half-written certificate never takes the name. 0, or an exit code
//  after printing why.
static int
s_save (zcert_t *cert, bool secret, const char *path, bool force)
{
    struct stat info;
    if (!force && lstat (path, &info) == 0)
        return cli_fail (CLI_CANTCREAT, "%s: exists (--force replaces it)", path);
    char temporary[4200];
    if (snprintf (temporary, sizeof temporary, "%s.tmp%ld", path, (long) getpid ())
        >= (int) sizeof temporary)
        return cli_fail (CLI_USAGE, "%s: the name is too long", path);
    unlink (temporary);
    errno = 0;
    //  The secret half is made private from its first byte, not chmod'ed
    //  after: no moment when others may read it.
    mode_t umask_was = umask (secret ? 077 : 022);
    int rc = secret ? zcert_save_secret (cert, temporary) : zcert_save_public (cert, temporary);
    umask (umask_was);
    if (rc != 0 || access (temporary, F_OK) != 0) {
        int error = errno ? errno : EIO;
        unlink (temporary);
        return cli_fail (CLI_CANTCREAT, "%s: cannot write: %s", path, strerror (error));
    }
    //  Without --force, link(2) takes the name only if it is still free:
    //  a file made there since the check above is not replaced.
    if (chmod (temporary, secret ? 0600 : 0644) != 0
        || (force ? rename (temporary, path) : link (temporary, path)) != 0) {
        int error = errno;
        unlink (temporary);
        return cli_fail (CLI_CANTCREAT, "%s: %s", path,
                         error == EEXIST ? "exists (--force replaces it)" : strerror (error));
    }
    if (!force)
        unlink (temporary);
    return 0;
}

int
cli_cmd_keygen (int argc, char **argv)
{
    static const struct option options[] = {
        {"force", no_argument, 0, 'f'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    bool force = false;
    int c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long (argc, argv, ":h", options, NULL)) != -1) {
        switch (c) {
            case 'f':
                force = true;
                break;
            case 'h':
                cli_help (S_COMMAND, stdout);
                return CLI_OK;
            default:
                return cli_usage (S_COMMAND, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind + 1 != argc)
        return cli_usage (S_COMMAND, "expected one NAME (NAME and NAME_secret are written)");
    const char *name = argv[optind];
    if (!*name || name[strlen (name) - 1] == '/')
        return cli_usage (S_COMMAND, "'%s' is not a file name", name);
    char secret[4096];
    if (snprintf (secret, sizeof secret, "%s_secret", name) >= (int) sizeof secret)
        return cli_usage (S_COMMAND, "%.40s...: the name is too long", name);
    struct stat info;
    if (!force)
        for (int i = 0; i < 2; i++)
            if (lstat (i ? secret : name, &info) == 0)
                return cli_fail (CLI_CANTCREAT, "%s: exists (--force replaces it)",
                                 i ? secret : name);
    zcert_t *cert = zcert_new ();
    if (!cert)
        return cli_fail (CLI_INTERNAL, "cannot make a key pair");
    const char *base = strrchr (name, '/');
    zcert_set_meta (cert, "name", "%s", base ? base + 1 : name);
    zcert_set_meta (cert, "created-by", "footfall keygen");
    //  The secret first: a public certificate alone is of no use.
    int rc = s_save (cert, true, secret, force);
    if (rc == 0 && (rc = s_save (cert, false, name, force)))
        unlink (secret);
    if (rc == 0)
        printf ("%s         the public certificate: the broker's --allow DIR (for a client or a "
                "worker), or --server-key (the broker's own)\n"
                "%s  the secret one, mode 0600, for --cert: keep it private\n"
                "public key: %s\n",
                name, secret, zcert_public_txt (cert));
    zcert_destroy (&cert);
    return rc;
}
