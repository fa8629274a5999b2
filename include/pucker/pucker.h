/* pucker: energy landscapes of elastic membranes with periodic arrays of dilational impurities.
 * This header only includes the public module headers. */
#ifndef PUCKER_PUCKER_H
#define PUCKER_PUCKER_H

#include "pucker/campaign.h"
#include "pucker/catalog.h"
#include "pucker/catalog_groups.h"
#include "pucker/cylinder.h"
#include "pucker/dense.h"
#include "pucker/energy.h"
#include "pucker/error.h"
#include "pucker/explore.h"
#include "pucker/fit.h"
#include "pucker/fourier.h"
#include "pucker/freesheet.h"
#include "pucker/hessian.h"
#include "pucker/fitdata.h"
#include "pucker/ising.h"
#include "pucker/lattice.h"
#include "pucker/model.h"
#include "pucker/observe.h"
#include "pucker/profile.h"
#include "pucker/relax.h"
#include "pucker/render.h"
#include "pucker/scan.h"
#include "pucker/spins.h"
#include "pucker/stop.h"
#include "pucker/store.h"
#include "pucker/structure.h"
#include "pucker/supercell.h"
#include "pucker/threshold.h"
#include "pucker/version.h"

#endif
