"""Live sensor input: Livox SDK 1 hosts and emulators, camera streams, the frame assembler, the live source."""
