/* cortex-m-rt's "device" feature includes this file for the weak aliases of the interrupt handlers.
   src/vectors.rs names every handler directly (DefaultHandler where unused), so it needs none. */
