/* The GUID or instantiation token of a native FMU.  In the repository the build
 * passes it (-DMODEL_GUID="..."); an FMU's sources/ carry a copy of this file with
 * its own value written in, so a rebuild from them checks the GUID too.  Compiled
 * with neither, the GUID is not checked. */
#ifndef MODEL_GUID
#define MODEL_GUID ""
#endif
