# tests of vm
