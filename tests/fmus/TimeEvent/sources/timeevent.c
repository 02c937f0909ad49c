/* TimeEvent: FMI 2.0 Model Exchange; the model is common/model_timeevent.h. */
#include "model_timeevent.h"
