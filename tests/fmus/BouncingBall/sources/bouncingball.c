/* BouncingBall: FMI 2.0 Model Exchange; the model is common/model_bouncingball.h. */
#include "model_bouncingball.h"
