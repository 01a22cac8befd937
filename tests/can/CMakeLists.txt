# tests of can
