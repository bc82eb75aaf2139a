/*  ff_version.h - the one place Footfall's version is written. */
#ifndef FF_VERSION_H_INCLUDED
#define FF_VERSION_H_INCLUDED

#define FF_VERSION "0.1.0"

#endif
