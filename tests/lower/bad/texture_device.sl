color f()
{
    return texture("/dev/zero", S, T);
}
