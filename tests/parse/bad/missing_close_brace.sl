color f()
{
    if (S < 0.5) {
        return color(1);
    return color(0);
}
