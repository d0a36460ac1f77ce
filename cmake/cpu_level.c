/* Exits 0 when this CPU runs the x86-64 micro-architecture level SPH_LEVEL (CMakeLists.txt). */
int main(void) {
  __builtin_cpu_init();
  return __builtin_cpu_supports(SPH_LEVEL) ? 0 : 1;
}
