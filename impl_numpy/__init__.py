"""The fast implementation: numpy over whole batches of samples, Embree (embreex) for every probe and shadow ray."""
